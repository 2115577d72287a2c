"""``ctgplan fly``: fly a whole mission in closed loop; write run.mcap and summary.json."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer

from ..missions.names import Planner, Solver
from .context import RunContext, Terminated, guarded, run_context
from .exit_codes import for_flight

if TYPE_CHECKING:
    from ..reports.commands.fly import StepProgress


class _StatusLine:
    """One status line on stderr: rewritten in place on a terminal, every 10 s otherwise."""

    def __init__(self, run: RunContext) -> None:
        self.run, self.tty = run, sys.stderr.isatty()
        self.last = -1e9

    def __call__(self, p: StepProgress) -> None:
        if self.run.verbosity != 0:      # quiet; or verbose, where each step has its own line
            return
        now = time.monotonic()
        if now - self.last < (0.5 if self.tty else 10.0):
            return
        self.last = now
        where = p.waypoint or "-"
        line = (f"t={p.t_s:6.0f} s  {p.phase:<18} -> {where:<10} solves {p.solves:5d}  "
                f"fallbacks {p.fallbacks:3d}  wall {p.wall_s:6.1f} s  "
                f"x{p.t_s / max(p.wall_s, 1e-9):5.1f} real time")
        typer.echo(("\r" + line) if self.tty else line, err=True, nl=not self.tty)

    def close(self) -> None:
        if self.tty and self.last > 0 and self.run.verbosity >= 0:
            typer.echo("", err=True)


class _Termination:
    """SIGTERM as an interrupt: raised at once, and again at the next planning step.

    A signal handler's exception can land inside code that swallows it (a
    library finalizer prints "Exception ignored" and goes on); the check at each
    step makes sure the run still stops and finishes its log.
    """

    def __init__(self) -> None:
        self.signum: int | None = None

    def handler(self, signum, frame) -> None:   # noqa: ARG002 - signal handler signature
        self.signum = signum
        raise Terminated(signum)

    def check(self) -> None:
        if self.signum is not None:
            raise Terminated(self.signum)


@contextmanager
def _native_stdout_to_stderr(active: bool):
    """Keep stdout for the JSON summary: some solvers (HiGHS) print to the C stdout."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def fly(
    ctx: typer.Context,
    mission_file: Path = typer.Argument(..., metavar="MISSION", help="Mission YAML file."),
    out: Optional[Path] = typer.Option(None, "--out", "-o",
                                       help="Output folder (default: out/fly-<mission file name>)."),
    seed: int = typer.Option(0, "--seed", min=0, max=2**32 - 1,
                             help="Seed of the disturbances (gusts), 0 to 2^32 - 1."),
    solver: Optional[Solver] = typer.Option(None, "--solver",
                                                  help="MILP solver (default: the mission's, scip)."),
    horizon: Optional[int] = typer.Option(None, "--horizon", min=2, max=60,
                                          help="Planning horizon H, steps."),
    planner: Optional[Planner] = typer.Option(
        None, "--planner", help="What flies the urban legs: ctg (the thesis, default), or the "
        "alternatives it rejects: obstacle-milp (obstacles in the MILP) or visibility (a "
        "visibility graph through the obstacles' corners). Same as --set guidance.planner=..."),
    max_sim_s: Optional[float] = typer.Option(None, "--max-sim-s", min=1.0,
                                              help="Simulated-time limit, s (then: timed out)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing run in --out."),
    force: bool = typer.Option(False, "--force", help="Fly even when the checks before flight "
                                                      "(ctgplan validate) find errors."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON on stdout."),
    overrides: Optional[list[str]] = typer.Option(
        None, "--set", metavar="KEY=VALUE", help="Override a planner parameter, e.g. "
        "--set milp.horizon_steps=10 --set simulation.gust_fps=4 (repeatable)."),
    known_reference: bool = typer.Option(
        True, "--known-reference/--no-known-reference",
        help="With a sensor, after a completed flight: fly the mission fully known too, for summary.json's "
             "sensor.time_lost_s (the flight's time less the fully known one's)."),
) -> None:
    """Fly a mission in closed-loop simulation: one MILP per 1 s planning step.

    Writes OUT/run.mcap (the log: states, plans, solves, events; Foxglove
    topics for a viewer) and OUT/summary.json. The checks of ``ctgplan
    validate`` run first: a mission with errors is refused (exit 4) unless
    --force. Exit codes: 0 completed, 7 completed with fallbacks,
    incursions or a clearance breach deeper than the tolerance,
    4 refused by the checks, 5 aborted, timed out or trapped, 2 bad input (or an output
    that cannot be written, or another run holding --out), 3 a planning or
    terrain failure, 130 interrupted by Ctrl-C (SIGINT), 143 by SIGTERM (the
    log and summary are still written).

    Examples:

        ctgplan fly missions/examples/city_block.yaml --out out/city

        ctgplan fly missions/examples/jacksboro.yaml --seed 3 --solver highs -o out/j3 --overwrite

        ctgplan fly missions/examples/u_trap.yaml --planner obstacle-milp -o out/u-milp
    """
    from ..reports.commands.fly import FlyOptions, fly_mission  # heavy: not for --help
    from ..reports.files.outputs import slug

    run = run_context(ctx)
    folder = out or Path("out") / f"fly-{slug(mission_file.stem)}"
    progress, termination = _StatusLine(run), _Termination()

    def on_step(p: StepProgress) -> None:
        termination.check()
        progress(p)

    old = signal.signal(signal.SIGTERM, termination.handler)
    try:
        with guarded(run), _native_stdout_to_stderr(as_json):
            try:
                summary = fly_mission(mission_file, folder, FlyOptions(
                    seed, solver.value if solver else None, horizon, max_sim_s, overwrite, force,
                    tuple(overrides or ()) + ((f"guidance.planner={planner.value}",) if planner else ()),
                    known_reference), on_step)
            finally:
                progress.close()
    finally:
        signal.signal(signal.SIGTERM, old)
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
    else:
        run.echo(_one_line(summary, folder))
    raise typer.Exit(for_flight(summary))


def _one_line(s: dict, folder: Path) -> str:
    from ..reports.analysis.clearance import breach_line

    st = s["solve_time_s"]
    clear = s["min_clearance"]
    breach = breach_line(s.get("clearance"))
    def fmt(v):
        return ("-" if v is None else f"{v:.0f} ft")
    solve = "-" if st["p95"] is None else f"median {st['median']:.3f} s, p95 {st['p95']:.3f} s"
    return (f"{s['mission']}: {s['outcome']}{(' (' + s['reason'] + ')') if s['reason'] else ''} "
            f"at t={s['mission_time_s']:.0f} s; {s['solves']} solves ({solve}), "
            f"{s['fallbacks']} fallbacks, {s['incursions']} incursions; clearance buildings "
            f"{fmt(clear['buildings_ft'])}, zones {fmt(clear['no_fly_zones_ft'])}, terrain "
            f"{fmt(clear['terrain_ft'])}; x{s['real_time_factor'] or 0:.1f} real time\n"
            f"  wrote {folder / 'run.mcap'}\n  wrote {folder / 'summary.json'}"
            + (f"\n  DEGRADED: {breach}" if breach else ""))
