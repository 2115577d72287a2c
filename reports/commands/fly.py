"""``fly`` as one entry point: mission file -> closed loop -> ``run.mcap`` + ``summary.json``.

Nothing is lost on a crash or a signal: the log is flushed as the run goes
(``run.mcap.part``), and on KeyboardInterrupt (Ctrl-C, or SIGTERM turned into
one by the CLI) or an unexpected error the log is finished, the summary
written with the outcome ``interrupted`` (or ``error``), and the exception
re-raised for the caller to map to its exit code.

The output folder is locked for the whole run (:mod:`.outputs`): a second
``fly`` into it is refused at once, and ``--overwrite`` never touches a run
in progress. The previous run stays in place until the new one is finished:
its log replaces ``run.mcap`` by a rename, then its summary replaces
``summary.json`` (a run refused by the checks, or one that fails before its
log is finished, leaves the previous run as it was).
"""

from __future__ import annotations

import errno
import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from ...missions.convert import sensor_dict, sensor_overrides
from ...missions.errors import CtgplanError, InputError, InvalidMissionError, OutputError
from ...missions.loader import load_mission
from ...missions.model import Mission
from ...missions.params import apply_overrides, assignments, deep_merge, params_to_dict
from ...planner.closed_loop import Flight
from ...planner.ctg_cache import CtgCache
from ...planner.records import Outcome, StepRecord
from ...planner.validate import validate
from ...terrain.world import World
from ..analysis.clearance import lowest_waypoint_agl_ft
from ..analysis.decisions import LOG, log_record
from ..analysis.summary import summarize
from ..files.outputs import locked_folder, write_bytes
from ..log import topics as lt
from ..log.writer import RunLog

LOG_NAME, SUMMARY_NAME = "run.mcap", "summary.json"


@dataclass(frozen=True)
class FlyOptions:
    seed: int = 0
    solver: str | None = None
    horizon: int | None = None
    max_sim_s: float | None = None
    overwrite: bool = False
    force: bool = False
    overrides: tuple[str, ...] = ()      # "milp.horizon_steps=10": planner parameters
    known_reference: bool = True         # with a sensor: fly the mission fully known too


@dataclass(frozen=True)
class StepProgress:
    """What a progress display needs after each planning step."""

    t_s: float
    max_sim_s: float
    phase: str
    waypoint: str | None
    solves: int
    fallbacks: int
    wall_s: float


def _version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def with_options(mission: Mission, o: FlyOptions) -> Mission:
    """The mission with the command line's solver, horizon and time limit applied."""
    over: dict = {}
    if o.solver:
        over.setdefault("milp", {})["solver"] = o.solver
    if o.horizon:
        over.setdefault("milp", {})["horizon_steps"] = o.horizon
    if o.max_sim_s:
        over.setdefault("simulation", {})["max_sim_s"] = o.max_sim_s
    sets = assignments(o.overrides)
    sensor = sets.pop("sensor", None)
    if sensor is not None:              # --set sensor.range_ft=600: the mission's sensor block
        if not isinstance(sensor, dict):
            raise InputError("--set sensor: expected sensor.KEY=VALUE, e.g. sensor.range_ft=600")
        mission = replace(mission, sensor=sensor_overrides(mission.sensor, sensor))
    over = deep_merge(over, sets)
    if not over:
        return mission
    params, problems = apply_overrides(mission.params, over)
    if params is None:
        raise InputError("; ".join(f"planner.{'.'.join(map(str, loc))}: {msg}" for loc, msg, _ in problems))
    return replace(mission, params=params)


def check_out(out: Path, overwrite: bool) -> None:
    """Refuse a folder holding a run (or a killed run's ``.part`` log) unless ``overwrite``.

    Called with the folder's lock held, so no other run can appear meanwhile.
    Nothing is deleted here: the new files replace the old ones when complete.
    """
    existing = [out / n for n in (LOG_NAME, SUMMARY_NAME, LOG_NAME + ".part") if (out / n).exists()]
    if existing and not overwrite:
        raise InputError(f"{out}: already holds {existing[0].name}; use --overwrite to replace it")


def fly_mission(mission_file: Path, out: Path, o: FlyOptions = FlyOptions(),
                progress: Callable[[StepProgress], None] | None = None) -> dict:
    """Fly a mission file; returns the summary (also written to ``out/summary.json``)."""
    mission = with_options(load_mission(mission_file), o)
    world, maps, errors = _checked(mission)
    if errors and not o.force:
        raise InvalidMissionError(
            f"{mission_file}: {len(errors)} problems found before flight (use --force to fly "
            "anyway):\n" + "\n".join(f"  {f.where}.{f.field}: {f.message}" for f in errors))
    with locked_folder(out, f"fly {mission_file}"):
        check_out(out, o.overwrite)
        return _fly(mission, world, maps, mission_file, out, o, progress)


def _checked(mission: Mission) -> tuple[World, CtgCache, list]:
    """The mission's world, the CTG maps its checks computed (flown as they are) and the
    errors the checks found."""
    world = World.from_mission(mission)
    maps = CtgCache()
    return world, maps, [f for f in validate(world, cache=maps) if f.severity == "error"]


def known_reference(mission: Mission, seed: int) -> dict:
    """The same mission flown with every building known (no sensor), as ``fly`` would: the
    outcome and mission time a sensor flight is compared with."""
    world, maps, _ = _checked(replace(mission, sensor=None))
    outcome: Outcome | None = None
    t_s = 0.0
    for r in Flight(world, seed, maps).records():
        if isinstance(r, Outcome):
            outcome = r
        elif isinstance(r, StepRecord):
            t_s = r.t_s
    if outcome is None:
        return {"outcome": "unfinished", "mission_time_s": t_s}
    return {"outcome": outcome.status, "mission_time_s": float(outcome.t_s)}


_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS, errno.EFBIG}


def _fly(mission: Mission, world: World, maps: CtgCache, mission_file: Path, out: Path,
         o: FlyOptions, progress: Callable[[StepProgress], None] | None) -> dict:
    meta = {"ctgplan": _version("ctgplan"), "ortools": _version("ortools"),
            "python": platform.python_version(), "mission": mission.name, "seed": o.seed,
            "solver": mission.params.milp.solver, "mission_file": str(mission_file)}
    log = RunLog(out / LOG_NAME, world, meta)
    for note in mission.notes:                 # load-time warnings (defaulted heights, ...)
        LOG.warning("%s: %s", mission_file, note)
        log.note(0.0, "warning", note)
    flight = Flight(world, o.seed, maps)
    t0 = time.perf_counter()
    counts = {"solves": 0, "fallbacks": 0}
    interrupted: KeyboardInterrupt | None = None
    error: Exception | None = None
    try:
        for r in flight.records():
            log.write(r, flight.world)
            log_record(r)
            if isinstance(r, StepRecord):
                counts["solves"] += len(r.solves)
                counts["fallbacks"] += bool(r.fallback)
                if progress is not None:
                    progress(StepProgress(r.t_s, mission.params.simulation.max_sim_s, r.phase,
                                      r.waypoint, counts["solves"], counts["fallbacks"],
                                      time.perf_counter() - t0))
    except KeyboardInterrupt as exc:
        interrupted = exc
    except OSError as exc:
        if exc.errno in _DISK_ERRNOS:      # the log cannot be written: nothing more to save
            raise OutputError(f"{log.part}: cannot write the log: {exc.strerror}") from None
        error = exc
    except Exception as exc:  # noqa: BLE001 - finish the log, then let the caller report it
        error = exc
    wall = time.perf_counter() - t0
    if interrupted is not None or error is not None:
        last = _last_time(log)
        reason = f"interrupted by {_signal_name(interrupted)}" if interrupted is not None else \
            f"internal error: {type(error).__name__}: {error}"
        log.write(Outcome("interrupted" if interrupted is not None else "error", last, reason))
    log.json(lt.TIMING, _last_time(log), {"t_s": _last_time(log), "source": "run", "run_s": wall})
    log.finish()
    summary = summarize(log.topics, meta, wall, params=params_to_dict(mission.params),
                        lowest_waypoint_agl_ft=lowest_waypoint_agl_ft(world),
                        sensor=sensor_dict(mission.sensor))
    write_bytes(out / SUMMARY_NAME, json.dumps(summary, indent=2) + "\n")
    if summary["sensor"] is not None and o.known_reference and summary["outcome"] == "completed":
        try:                  # the summary is on disk already: rewritten with the reference
            summary["sensor"] = with_reference(summary, mission, o.seed)
        except KeyboardInterrupt as exc:
            interrupted = exc
        else:
            write_bytes(out / SUMMARY_NAME, json.dumps(summary, indent=2) + "\n")
    if interrupted is not None:
        raise interrupted
    if error is not None:
        raise error
    return summary


def with_reference(summary: dict, mission: Mission, seed: int) -> dict:
    """The summary's sensor block (of a completed flight) with the fully known flight beside
    it: ``known`` (its outcome and mission time) and ``time_lost_s`` (this flight's time less
    that one, when it completed too)."""
    LOG.info("flying %s fully known, the reference of the sensor flight", mission.name)
    try:
        ref = known_reference(mission, seed)
    except (CtgplanError, ValueError, RuntimeError) as exc:     # the sensor flight stands
        ref = {"outcome": "error", "reason": f"{type(exc).__name__}: {exc}", "mission_time_s": None}
    lost = summary["mission_time_s"] - ref["mission_time_s"] if ref["outcome"] == "completed" else None
    return {**summary["sensor"], "known": ref, "time_lost_s": lost}


def _signal_name(exc: KeyboardInterrupt) -> str:
    """``SIGTERM`` for a termination signal (see cli.context.Terminated), else "a signal"."""
    return str(exc.args[0]) if exc.args and str(exc.args[0]).startswith("SIG") else "a signal"


def _last_time(log: RunLog) -> float:
    states = log.topics.get("/ctgplan/state", [])
    return float(states[-1]["t_s"][-1]) if states else 0.0
