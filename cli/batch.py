"""``ctgplan batch``: missions x seeds in parallel, summaries, JUnit, gates."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer

from ..missions.errors import CtgplanError, InputError
from .context import guarded, run_context
from .exit_codes import ExitCode, for_error, for_flight

if TYPE_CHECKING:
    from ..reports.commands.fly import FlyOptions


class ReportKind(str, Enum):
    """What ``batch`` writes to OUT/report."""

    summary = "summary"
    full = "full"
    none = "none"


def fly_run(mission: str, folder: str, options: FlyOptions) -> tuple[int, str]:
    """One batch run, in its worker process: the flight, its exit code and a message."""
    from ..reports.commands.fly import fly_mission

    try:
        summary = fly_mission(Path(mission), Path(folder), options)
    except CtgplanError as exc:
        return int(for_error(exc)), str(exc).splitlines()[0]
    except Exception as exc:  # noqa: BLE001 - the worker reports every failure as its row
        return int(ExitCode.INTERNAL), f"internal error: {type(exc).__name__}: {exc}"
    return int(for_flight(summary)), ""


def batch(
    ctx: typer.Context,
    missions: list[Path] = typer.Argument(..., metavar="MISSIONS...", help="Mission files."),
    out: Path = typer.Option(..., "--out", "-o", help="Batch folder (one sub-folder per run)."),
    seeds: int = typer.Option(1, "--seeds", min=1, help="Seeds 0..K-1 per mission."),
    jobs: int = typer.Option(1, "--jobs", "-j", min=1, help="Runs in parallel."),
    sets: Optional[list[str]] = typer.Option(
        None, "--set", metavar="[NAME:]KEY=VALUE[,KEY=VALUE]",
        help="A parameter set to run every mission with (repeatable: one set each), e.g. "
             "--set fast:milp.horizon_steps=10."),
    gate: Optional[Path] = typer.Option(None, "--gate", help="Gate file (YAML)."),
    timeout_s: float = typer.Option(1800.0, "--timeout-s", help="Per-run wall-clock timeout."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                            help="Dask scheduler address, or 'local' for a LocalCluster."),
    report: ReportKind = typer.Option(
        ReportKind.summary, "--report",
        help="OUT/report: summary (one page comparing the runs, each linked to its folder), "
             "full (every run's page too: slow for many runs) or none."),
    no_report: bool = typer.Option(False, "--no-report", help="Write no report (--report none)."),
) -> None:
    """Fly every mission for seeds 0..K-1 (and each parameter set), in parallel.

    Writes OUT/<run>/run.mcap + summary.json, OUT/summary.json, OUT/summary.csv,
    OUT/junit.xml and OUT/report/index.html (the runs compared; --report full
    adds each run's page). Rerunning with the same OUT skips
    finished runs. Exit 0 when every gate holds, 6 when one fails (each failure
    is printed with its run and gate).

    Gate file keys: completion_required (default true), max_incursions,
    max_fallbacks, solve_time_p95_s, solve_time_max_s, max_step_latency_s (the
    slowest whole planning step: maps, task, builds, solves), max_limit_ratio,
    max_time_ratio, min_clearance_ft (the least 3-D clearance flown: one number
    for buildings and no-fly zones, or {buildings: 18, terrain: 25}),
    mission_time_ratio: {baseline: OTHER/summary.json, max: 1.1}.

    Examples:

        ctgplan batch missions/examples/*.yaml --seeds 3 --jobs 2 --out out/batch

        ctgplan batch missions/examples/city_block.yaml --gate gates.yaml --out out/ci
    """
    from ..reports.commands.batch import gate_message, load_gates, plan_runs, run_and_gate

    run = run_context(ctx)
    with guarded(run):
        parsed = []
        for i, item in enumerate(sets or []):
            name, sep, rest = item.partition(":")
            if not sep or "=" in name:
                name, rest = f"set{i + 1}", item
            parsed.append((name, tuple(x for x in rest.split(",") if x)))
        for m in missions:
            if not m.is_file():
                raise InputError(f"{m}: no such mission file")
        gates = load_gates(gate) if gate else {}
        specs = plan_runs(missions, seeds, parsed)

        def progress(done: int, total: int, failed: int, left_s: float) -> None:
            if run.verbosity >= 0:
                typer.echo(f"batch: {done}/{total} runs done, {failed} not completed, "
                           f"about {left_s:.0f} s left", err=True)

        rows, fails = run_and_gate(specs, out, fly_run, gates, gate.parent if gate else None, jobs,
                                   timeout_s, scheduler, progress,
                                   "none" if no_report else report.value)
        for f in fails:
            typer.echo(gate_message(f), err=True)
        completed = sum(r["summary"].get("outcome") == "completed" for r in rows)
        run.echo(f"batch: {len(rows)} runs, {completed} completed, {len(fails)} gate failures; "
                 f"wrote {out / 'summary.json'}, {out / 'summary.csv'}, {out / 'junit.xml'}")
    raise typer.Exit(ExitCode.GATE if fails else ExitCode.OK)
