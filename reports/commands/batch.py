"""``ctgplan batch``: many missions x seeds (x parameter sets) in parallel, with CI gates.

Each run is the flight function (``reports.commands.fly.fly_mission``, typed
``FlyOptions``) in its own worker process (so a run that crashes or hangs past
``timeout_s`` is killed and recorded, and the batch goes on),
writing ``OUT/<run>/run.mcap`` and ``summary.json``. Runs whose folder already
holds a finished summary are skipped (resumable). The runs go to a local pool
of ``jobs`` worker slots, or to a Dask cluster (``scheduler``: an address, or
"local" for a LocalCluster): the same function runs either way, so results are
identical. Writes ``OUT/summary.json``, ``OUT/summary.csv`` and
``OUT/junit.xml`` (one test case per run, failing when a gate fails).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import multiprocessing
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from ...missions.errors import InputError
from ...missions.inputs import read_text_capped
from ...missions.yamlsafe import MAX_BYTES as MAX_GATE_BYTES
from ...missions.yamlsafe import load_yaml
from ..files.outputs import locked_folder, slug, write_bytes
from .fly import FlyOptions

FINISHED = ("completed", "aborted", "timed_out")


@dataclass(frozen=True)
class RunSpec:
    mission: str
    seed: int
    overrides: tuple[str, ...] = ()
    set_name: str = ""
    name: str = ""          # the run's folder under OUT: unique, a safe slug (plan_runs)

    def __post_init__(self) -> None:
        if not self.name:   # never OUT itself: a spec built by hand gets its own folder
            stem = slug(f"{Path(self.mission).stem}-s{self.seed}"
                        + (f"-{self.set_name}" if self.set_name else ""))
            object.__setattr__(self, "name", stem)


def mission_keys(missions: list[Path]) -> dict[str, str]:
    """A folder-safe key per mission file, unique and the same on every rerun (resume).

    The file's stem, as a slug; files with the same stem in different folders
    (``a/m.yaml``, ``b/m.yaml``) also get 8 hex digits of their resolved path.
    """
    paths = {str(m): Path(m).resolve() for m in missions}
    stems: dict[str, set[Path]] = {}
    for p in paths.values():
        stems.setdefault(slug(p.stem).lower(), set()).add(p)
    keys = {}
    for m, p in paths.items():
        key = slug(p.stem)
        if len(stems[key.lower()]) > 1:
            key += "-" + hashlib.sha256(str(p).encode()).hexdigest()[:8]
        keys[m] = key
    return keys


def plan_runs(missions: list[Path], seeds: int, sets: list[tuple[str, tuple[str, ...]]]) -> list[RunSpec]:
    sets = sets or [("", ())]
    keys = mission_keys(missions)
    taken: set[str] = set()
    return [RunSpec(str(m), s, ov, name, slug(f"{keys[str(m)]}-s{s}" + (f"-{name}" if name else ""),
                                            taken, max_len=120))
            for m in missions for s in range(seeds) for name, ov in sets]


FlyRun = Callable[[str, str, FlyOptions], tuple[int, str]]
"""The flight of one run in its worker process: (mission, folder, options) -> (exit code, message).

The command line passes its own (``cli.batch.fly_run``), which maps outcomes and
errors to the CLI's exit codes; it must be a module-level function (it is
pickled to the worker)."""

# the worker processes fork from a server that has ctgplan imported already, so a run
# does not pay the interpreter's and the libraries' start-up again
_PRELOAD = ["ctgplan.reports.commands.fly"]


def _context() -> Any:
    """Forkserver with ctgplan preloaded; spawn where there is no forkserver."""
    try:
        ctx = multiprocessing.get_context("forkserver")
    except ValueError:              # no forkserver on this platform
        return multiprocessing.get_context("spawn")
    ctx.set_forkserver_preload(_PRELOAD)
    return ctx


def _child(fly: FlyRun, mission: str, folder: str, options: FlyOptions, conn) -> None:
    """The worker process: fly, send (code, message), exit with the code."""
    code, message = fly(mission, folder, options)
    conn.send((code, message))
    conn.close()
    sys.exit(code)


def execute(spec: RunSpec, out_dir: str, timeout_s: float, fly: FlyRun) -> dict[str, Any]:
    """One run in its own worker process; always returns a row (never raises).

    A run that crashes (a signal, a segfault in a solver) or passes ``timeout_s``
    (killed) is recorded, and the batch goes on.
    """
    folder = Path(out_dir) / spec.name
    options = FlyOptions(seed=spec.seed, overwrite=True, overrides=spec.overrides)
    t0 = time.perf_counter()
    receive, send = multiprocessing.Pipe(duplex=False)
    proc = _context().Process(target=_child, args=(fly, spec.mission, str(folder), options, send),
                              daemon=True)
    proc.start()
    send.close()
    proc.join(timeout_s)
    code: int | None
    if proc.is_alive():
        proc.kill()
        proc.join()
        code, message = None, f"killed after the per-run timeout of {timeout_s:g} s"
    else:
        try:                        # the pipe is closed without a message when the child died
            code, message = receive.recv() if receive.poll() else (None, "")
        except EOFError:
            code = None
        if code is None:
            code = proc.exitcode
            message = f"the run's process died ({_died(code)})"
    receive.close()
    summary = folder / "summary.json"
    s = json.loads(summary.read_text()) if summary.exists() and code is not None else {}
    if code is None:
        s = {"outcome": "timeout", "reason": message}
    elif not s:
        s = {"outcome": "error", "reason": message or f"exit code {code}"}
    return {"run": spec.name, "mission": spec.mission, "seed": spec.seed, "set": spec.set_name,
            "exit_code": code, "batch_wall_s": time.perf_counter() - t0, "summary": s}


def _died(code: int | None) -> str:
    if code is not None and code < 0:
        return f"signal {signal.Signals(-code).name}"
    return f"exit code {code}"


def _done(out: Path, spec: RunSpec) -> dict[str, Any] | None:
    path = out / spec.name / "summary.json"
    if not path.exists():
        return None
    s = json.loads(path.read_text())
    if s.get("outcome") not in FINISHED:
        return None
    return {"run": spec.name, "mission": spec.mission, "seed": spec.seed, "set": spec.set_name,
            "exit_code": None, "batch_wall_s": 0.0, "summary": s, "resumed": True}


def run_batch(specs: list[RunSpec], out: Path, fly: FlyRun, jobs: int = 1, timeout_s: float = 1800.0,
              scheduler: str | None = None,
              progress: Callable[[int, int, int, float], None] | None = None) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    todo: list[RunSpec] = []
    for spec in specs:
        done = _done(out, spec)
        if done is not None:
            rows.append(done)
        else:
            todo.append(spec)
    t0, failed = time.perf_counter(), 0

    def tick(row):
        nonlocal failed
        failed += row["summary"].get("outcome") != "completed"
        rows.append(row)
        if progress:
            n_done = len(rows)
            elapsed = time.perf_counter() - t0
            per = elapsed / max(n_done - (len(specs) - len(todo)), 1)
            progress(n_done, len(specs), failed, per * (len(specs) - n_done))

    if scheduler:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=False,
                               dashboard_address=None) if scheduler == "local" else None
        with Client(cluster if cluster is not None else scheduler) as client:
            futures = [client.submit(execute, s, str(out), timeout_s, fly, pure=False) for s in todo]
            for fut in dask_completed(futures):
                tick(fut.result())
        if cluster is not None:
            cluster.close()
    else:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            for fut in as_completed([pool.submit(execute, s, str(out), timeout_s, fly) for s in todo]):
                tick(fut.result())
    order = {s.name: i for i, s in enumerate(specs)}
    return sorted(rows, key=lambda r: order[r["run"]])


def run_and_gate(specs: list[RunSpec], out: Path, fly: FlyRun, gates: dict[str, Any],
                 gate_base: Path | None, jobs: int = 1, timeout_s: float = 1800.0, scheduler: str | None = None,
                 progress: Callable[[int, int, int, float], None] | None = None,
                 report: str = "none") -> tuple[list[dict], list[dict]]:
    """The whole batch with OUT locked: the runs, the gates, the tables, the report
    (``report``: none, summary (the comparison of the runs) or full (every run's page too))."""
    with locked_folder(out, f"batch of {len(specs)} runs"):
        rows = run_batch(specs, out, fly, jobs, timeout_s, scheduler, progress)
        fails = check_gates(rows, gates, gate_base)
        write_outputs(out, rows, fails, gates)
        if report != "none":
            from .report import write_report
            write_report([out / r["run"] for r in rows if (out / r["run"] / "run.mcap").exists()],
                         out / "report", overwrite=True, full=report == "full")
    return rows, fails


# -- gates ------------------------------------------------------------------------------------
GATE_KEYS = ("completion_required", "max_incursions", "max_fallbacks", "solve_time_p95_s",
             "solve_time_max_s", "mission_time_ratio", "max_limit_ratio", "max_time_ratio",
             "min_clearance_ft", "max_step_latency_s")
CLEARANCE_CLASSES = ("buildings", "no_fly_zones", "terrain")


def load_gates(path: Path) -> dict[str, Any]:
    try:
        gates = load_yaml(read_text_capped(path, MAX_GATE_BYTES, "gate file"), path)[0] or {}
    except InputError as exc:
        raise InputError(f"{path}: cannot read the gate file: {exc}") from exc
    if not isinstance(gates, dict):
        raise InputError(f"{path}: the gate file must hold a mapping of gate: limit")
    unknown = sorted(set(gates) - set(GATE_KEYS))
    if unknown:
        raise InputError(f"{path}: unknown gate {unknown[0]!r}; the gates are {', '.join(GATE_KEYS)}")
    if "min_clearance_ft" in gates:
        gates = {**gates, "min_clearance_ft": _clearance_gate(path, gates["min_clearance_ft"])}
    return gates


def _clearance_gate(path: Path, value: Any) -> dict[str, float]:
    """``min_clearance_ft``: one number (buildings and no-fly zones) or a limit per class."""
    limits = value if isinstance(value, dict) else {"buildings": value, "no_fly_zones": value}
    out = {}
    for k, v in limits.items():
        if k not in CLEARANCE_CLASSES:
            raise InputError(f"{path}: min_clearance_ft.{k}: unknown class; the classes are "
                             f"{', '.join(CLEARANCE_CLASSES)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v == v or v < 0:
            raise InputError(f"{path}: min_clearance_ft{'.' + k if isinstance(value, dict) else ''}: "
                             f"a clearance in ft >= 0, not {v!r}")
        out[str(k)] = float(v)
    return out


def check_gates(rows: list[dict], gates: dict[str, Any], base: Path | None) -> list[dict]:
    """Every gate a run fails: {run, gate, value, limit}."""
    baseline = {}
    ratio = gates.get("mission_time_ratio")
    if ratio:
        bpath = Path(ratio["baseline"])
        if base is not None and not bpath.is_absolute():
            bpath = base / bpath
        baseline = {r["run"]: r["summary"].get("mission_time_s")
                    for r in json.loads(bpath.read_text())["runs"]}
    fails = []
    for r in rows:
        s = r["summary"]

        def fail(gate, value, limit, run=r["run"]):
            fails.append({"run": run, "gate": gate, "value": value, "limit": limit})

        if gates.get("completion_required", True) and s.get("outcome") != "completed":
            fail("completion_required", s.get("outcome"), "completed")
            continue
        for gate, key in (("max_incursions", "incursions"), ("max_fallbacks", "fallbacks")):
            if gate in gates and s.get(key, 0) > gates[gate]:
                fail(gate, s.get(key), gates[gate])
        st = s.get("solve_time_s") or {}
        for gate, key in (("solve_time_p95_s", "p95"), ("solve_time_max_s", "max")):
            if gate in gates and st.get(key) is not None and st[key] > gates[gate]:
                fail(gate, st[key], gates[gate])
        latency = (s.get("step_latency_s") or {}).get("max")
        if "max_step_latency_s" in gates and latency is not None \
                and latency > gates["max_step_latency_s"]:
            fail("max_step_latency_s", latency, gates["max_step_latency_s"])
        # flown / limit of speeds and accelerations; flown / lower bound of the leg times
        for gate in ("max_limit_ratio", "max_time_ratio"):
            if gate in gates and s.get(gate) is not None and s[gate] > gates[gate]:
                fail(gate, s[gate], gates[gate])
        for cls, limit in (gates.get("min_clearance_ft") or {}).items():
            least = ((s.get("clearance") or {}).get(cls) or {}).get("min_ft")
            if least is not None and least < limit:
                fail(f"min_clearance_ft.{cls}", least, limit)
        if ratio and baseline.get(r["run"]):
            value = s["mission_time_s"] / baseline[r["run"]]
            if value > ratio["max"]:
                fail("mission_time_ratio", value, ratio["max"])
    return fails


# -- outputs ----------------------------------------------------------------------------------
CSV_COLUMNS = ("run", "mission", "seed", "set", "planner", "outcome", "mission_time_s", "time_ratio",
               "min_clearance_buildings_ft", "min_clearance_zones_ft", "solves", "fallbacks",
               "incursions", "solve_median_s", "solve_p95_s", "solve_max_s", "binaries_max",
               "vars_max", "real_time_factor", "max_limit_ratio", "max_time_ratio", "reason")


def write_outputs(out: Path, rows: list[dict], fails: list[dict], gates: dict) -> None:
    write_bytes(out / "summary.json", json.dumps({"runs": rows, "gates": gates, "failures": fails},
                                                 indent=1, default=str) + "\n")
    table = io.StringIO(newline="")
    w = csv.writer(table)
    w.writerow(CSV_COLUMNS)
    for r in rows:
        s, st = r["summary"], r["summary"].get("solve_time_s") or {}
        c, size = s.get("min_clearance") or {}, s.get("model_size") or {}
        w.writerow([r["run"], r["mission"], r["seed"], r["set"], s.get("planner"), s.get("outcome"),
                    s.get("mission_time_s"), s.get("time_ratio"), c.get("buildings_ft"),
                    c.get("no_fly_zones_ft"), s.get("solves"), s.get("fallbacks"),
                    s.get("incursions"), st.get("median"), st.get("p95"), st.get("max"),
                    (size.get("n_binaries") or {}).get("max"), (size.get("n_vars") or {}).get("max"),
                    s.get("real_time_factor"), s.get("max_limit_ratio"),
                    s.get("max_time_ratio"), s.get("reason", "")])
    write_bytes(out / "summary.csv", table.getvalue())
    by_run: dict[str, list[dict]] = {}
    for f_ in fails:
        by_run.setdefault(f_["run"], []).append(f_)
    cases = []
    for r in rows:
        t = r["summary"].get("wall_time_s") or 0.0
        body = "".join("<failure message=" + quoteattr(gate_message(x)) + ">"
                       + escape(r["summary"].get("reason", "") or "") + "</failure>"
                       for x in by_run.get(r["run"], []))
        cases.append(f'<testcase classname="ctgplan.batch" name={quoteattr(r["run"])} time="{t:.3f}">'
                     f"{body}</testcase>")
    write_bytes(
        out / "junit.xml",
        f'<?xml version="1.0" encoding="utf-8"?>\n<testsuite name="ctgplan batch" tests="{len(rows)}" '
        f'failures="{len(by_run)}">\n' + "\n".join(cases) + "\n</testsuite>\n")


def gate_message(f: dict) -> str:
    return f"{f['run']}: gate {f['gate']} failed: {f['value']} (limit {f['limit']})"
