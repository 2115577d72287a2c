"""The run summary, computed from the log's topics (so ``fly`` and ``report`` agree).

``summarize`` takes the decoded JSON topics (as written, or read back from an
MCAP file) and returns the dict written to ``summary.json``. Simulated
figures (outcome, times, clearances, counts) are reproducible; the wall-clock
ones (solve times, wall time, real-time factor) are measurements.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...planner.milp.solve import wall_limited
from ..log import messages
from ..log import topics as lt
from . import limits as lm
from .clearance import Required, account

GROUND_PHASES = ("takeoff", "landing")     # near the ground by design: not en-route terrain clearance


def _stats(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "p95": None, "max": None}
    a = np.asarray(values, float)
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def _min_or_none(values) -> float | None:
    vals = [v for v in values if np.isfinite(v)]
    return float(min(vals)) if vals else None


def wall_limited_solves(steps: list[Any]) -> int:
    """The solves the wall-clock limit stopped (not the node limit): the plans that depend
    on the machine's speed."""
    return sum(1 for st in steps for q in st.get("solves", [])
               if isinstance(q, dict) and wall_limited(str(q.get("message", ""))))


def step_solve_times(topics: dict[str, list[Any]]) -> list[float]:
    """Wall-clock build + solve time of every planning step that solved something."""
    return [float(m["build_s"]) + float(m["solve_s"]) for m in topics.get(lt.TIMING, [])
            if m.get("source") == "step" and m.get("solves")]


def step_latencies(topics: dict[str, list[Any]]) -> list[float]:
    """Wall-clock time of every planning step, whole (maps, task, builds, solves)."""
    return [float(m["total_s"]) for m in topics.get(lt.TIMING, [])
            if m.get("source") == "step" and isinstance(m.get("total_s"), (int, float))]


def step_period_s(params: dict[str, Any] | None) -> float:
    """The planning period (``milp.step_s``) of a log's parameters; 1 s when unreadable."""
    try:
        v = float((params or {})["milp"]["step_s"])
    except (KeyError, TypeError, ValueError):
        return 1.0
    return v if np.isfinite(v) and v > 0 else 1.0


def clearances(topics: dict[str, list[Any]]) -> dict[str, float | None]:
    tr = track(topics)
    c = tr.clear
    return {"buildings_ft": _min_or_none(c["building_ft"]),
            "no_fly_zones_ft": _min_or_none(c["zone_ft"]),
            "terrain_ft": _min_or_none(c["terrain_ft"][~tr.near_ground]),
            "terrain_all_phases_ft": _min_or_none(c["terrain_ft"])}


@dataclass(frozen=True)
class Track:
    """The truth samples of a log as arrays: times, states, phases and clearances."""

    t: np.ndarray              # (N,)
    x: np.ndarray              # (N, 9)
    phase: np.ndarray          # (N,) str
    clear: dict[str, np.ndarray]
    wind: np.ndarray | None = None   # (N, 2) the truth's wind (north, east), ft/s

    @property
    def near_ground(self) -> np.ndarray:
        """Samples of take-off and landing (near the ground by design)."""
        return np.isin(np.char.partition(self.phase, ":")[:, 0], GROUND_PHASES) if len(self.phase) \
            else np.zeros(0, bool)


def track(topics: dict[str, list[Any]]) -> Track:
    states = topics.get(lt.STATE, [])
    keys = ("building_ft", "zone_ft", "terrain_ft")
    if not states:
        return Track(np.zeros(0), np.zeros((0, 9)), np.zeros(0, str), {k: np.zeros(0) for k in keys})
    return Track(np.concatenate([np.asarray(m["t_s"], float) for m in states]),
                 np.concatenate([messages.rows(m) for m in states]),
                 np.concatenate([[m["phase"]] * len(m["t_s"]) for m in states]).astype(str),
                 {k: np.concatenate([messages.clearance(m, k) for m in states]) for k in keys},
                 np.concatenate([np.column_stack([m.get("wind_north_fps", np.zeros(len(m["t_s"]))),
                                                  m.get("wind_east_fps", np.zeros(len(m["t_s"])))])
                                 for m in states]).astype(float))


def legs(topics: dict[str, list[Any]], lim: lm.Limits | None = None) -> list[dict[str, Any]]:
    """One row per waypoint reached: planned vs flown arrival, distance, speed, clearances,
    the lower bound of the leg's time and the ratio to it, and (with ``lim``) the worst
    flown/limit ratios.

    A leg runs from the previous arrival (or the start) to the waypoint's arrival;
    its terrain clearance leaves out take-off and landing (near the ground by design).
    ``held_s``: the time the operator held the vehicle in the leg (``stop_planner``
    until ``launch_planner``; ``interrupted`` then).
    Planned arrival: from the first step of the leg whose plan reached the
    waypoint itself (not a local waypoint short of it) within its horizon:
    t + 1 s + its arrival step.
    """
    tr = track(topics)
    t, x, clear, ground = tr.t, tr.x, tr.clear, tr.near_ground
    arrivals = [m for m in topics.get(lt.TRANSITION, []) if m["transition"]["kind"] == "arrival"]
    steps = topics.get(lt.STEP, [])
    incs = [m["incursion"]["at_s"] for m in topics.get(lt.INCURSION, [])]
    bounds = topics.get(lt.LEG, [])
    out, t0 = [], 0.0
    for a in arrivals:
        name, t1 = a["transition"]["name"], float(a["t_s"])
        sel = (t > t0) & (t <= t1)
        pts = x[sel, :3]
        dist = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0
        planned = None
        leg_steps = [s for s in steps if t0 <= s["t_s"] < t1 and s.get("waypoint") == name]
        target = next((s["goal_ft"] for s in reversed(leg_steps) if "goal_ft" in s), None)
        for s in leg_steps:
            step = s["solves"][-1].get("arrival_step") if s["solves"] else None
            if step is not None and "goal_ft" in s and target is not None and np.linalg.norm(
                    np.subtract(s["goal_ft"], target)) < 1.0:
                planned = float(s["t_s"]) + 1.0 + float(step)
                break
        row = {"waypoint": name, "from_s": t0, "arrival_s": t1, "planned_arrival_s": planned,
               "duration_s": t1 - t0, "distance_ft": dist,
               "average_speed_fps": dist / (t1 - t0) if t1 > t0 else None,
               "min_clearance_buildings_ft": _min_or_none(clear["building_ft"][sel]),
               "min_clearance_no_fly_zones_ft": _min_or_none(clear["zone_ft"][sel]),
               "min_clearance_terrain_ft": _min_or_none(clear["terrain_ft"][sel & ~ground]),
               "incursions": sum(1 for i in incs if t0 < i <= t1),
               "fallbacks": sum(1 for s in steps if s.get("fallback") and t0 <= s["t_s"] < t1)}
        row.update(_leg_bound(bounds, name, t0, t1))
        held = sel & (tr.phase == "hold")
        row["held_s"] = float(np.diff(t[sel], prepend=t0)[held[sel]].sum()) if held.any() else 0.0
        row["interrupted"] = bool(held.any())
        if lim is not None:
            acc = lm.account(t, x, lim, sel, tr.wind)
            row["limits"] = acc
            row["max_limit_ratio"] = lm.worst(acc)
        out.append(row)
        t0 = t1
    return out


def _leg_bound(bounds: list[dict[str, Any]], name: str, t0: float, t1: float) -> dict[str, Any]:
    """The lower bound logged when the leg to ``name`` began, and flown / bound: from the
    state the flight began the leg in; ``free_entry_bound_s`` from any (the mission's
    bound sums these; logs before it have the one bound)."""
    b = next((m["bound"] for m in reversed(bounds)
              if m["waypoint"] == name and t0 - 1e-9 <= float(m["t_s"]) <= t1), None)
    if b is None or "bound_s" not in b:
        return {"lower_bound_s": None, "free_entry_bound_s": None, "time_ratio": None}
    bound = float(b["bound_s"])
    return {"lower_bound_s": bound, "free_entry_bound_s": float(b.get("free_entry_s", bound)),
            "entry_speed_fps": b.get("entry_speed_fps"), "shortest_way_ft": float(b["path_ft"]),
            "time_ratio": (t1 - t0) / bound if bound > 0 else None}


def limit_summary(topics: dict[str, list[Any]], lim: lm.Limits, tr: Track) -> dict[str, Any]:
    """Worst flown/limit ratios over the whole run (``tr``: its truth samples), the plans'
    worst, the envelope's holds."""
    acc = lm.account(tr.t, tr.x, lim, wind=tr.wind)
    return {"flown": acc, "max_limit_ratio": lm.worst(acc),
            "plans_max_limit_ratio": lm.plan_ratio(topics.get(lt.STEP, []), lim),
            "envelope": lm.saturation(topics.get(lt.STATE, []))}


def model_sizes(steps: list[dict[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Median and largest model of the runs' solves: variables, binaries, rows."""
    solves = [q for s in steps for q in s["solves"]]
    return {k: {"median": float(np.median([q[k] for q in solves])) if solves else None,
                "max": float(max(q[k] for q in solves)) if solves else None}
            for k in ("n_vars", "n_binaries", "n_rows")}


def _planner(params: dict[str, Any] | None) -> str | None:
    g = params.get("guidance") if isinstance(params, dict) else None
    return str(g.get("planner", "ctg")) if isinstance(g, dict) else None


def summarize(topics: dict[str, list[Any]], meta: dict[str, Any], wall_time_s: float | None = None,
              interrupted: bool = False, truncated: bool = False,
              params: dict[str, Any] | None = None,
              lowest_waypoint_agl_ft: float | None = None,
              sensor: dict[str, Any] | None = None) -> dict[str, Any]:
    """The summary of a run; ``params`` (the resolved parameters as a dict) adds the limit
    and clearance accounting (``lowest_waypoint_agl_ft``: see :mod:`.clearance`)."""
    outcomes = topics.get(lt.OUTCOME, [])
    outcome = outcomes[-1] if outcomes else None
    states = topics.get(lt.STATE, [])
    last_t = float(states[-1]["t_s"][-1]) if states else 0.0
    status = outcome["status"] if outcome else ("interrupted" if interrupted else "truncated")
    mission_time = float(outcome["t_s"]) if outcome else last_t
    steps = topics.get(lt.STEP, [])
    statuses: dict[str, int] = {}
    for s in steps:
        for solve in s["solves"]:
            statuses[solve["status"]] = statuses.get(solve["status"], 0) + 1
    arrivals = [{"waypoint": m["transition"]["name"], "t_s": float(m["t_s"])}
                for m in topics.get(lt.TRANSITION, []) if m["transition"]["kind"] == "arrival"]
    touchdowns = [{"at": m["transition"]["name"], "t_s": float(m["t_s"])}
                  for m in topics.get(lt.TRANSITION, []) if m["transition"]["kind"] == "touchdown"]
    incs = [m["incursion"] for m in topics.get(lt.INCURSION, [])]
    times, latency = step_solve_times(topics), step_latencies(topics)
    period_s = step_period_s(params)
    if wall_time_s is None:
        runs = [m for m in topics.get(lt.TIMING, []) if m.get("source") == "run"]
        wall_time_s = float(runs[-1]["run_s"]) if runs else None
    fallbacks = sum(1 for s in steps if s.get("fallback"))
    try:
        lim = lm.Limits.from_params(params) if params is not None else None
    except (KeyError, TypeError, ValueError):      # a log's parameters are untrusted input
        lim = None
    leg_rows = legs(topics, lim)
    known = [r for r in leg_rows if r["lower_bound_s"] is not None]
    bound_total = sum(r["free_entry_bound_s"] for r in known)     # a bound for any flight
    # an operator's stop (stop_planner: the vehicle holds until launched) is not the
    # planner's time: such a leg keeps its ratio but is not the worst leg's
    ratios = [r["time_ratio"] for r in known if r["time_ratio"] is not None and not r["interrupted"]]
    tr = track(topics)
    limits = limit_summary(topics, lim, tr) if lim is not None else None
    req = Required.from_params(params, lowest_waypoint_agl_ft)
    clear = account(tr.t, tr.x, tr.clear, tr.near_ground, req) if req is not None else None
    summary = {
        "mission": meta.get("mission"),
        "outcome": status,
        "reason": outcome["reason"] if outcome else ("interrupted by a signal" if interrupted
                                                     else "log ends before the outcome"),
        "mission_time_s": mission_time,
        "arrivals": arrivals,
        "touchdown": touchdowns[-1] if touchdowns else None,
        "planning_steps": len(steps),
        "solves": sum(statuses.values()),
        "solve_status": statuses,
        "fallbacks": fallbacks,
        "fallback_steps": [float(s["t_s"]) for s in steps if s.get("fallback")],
        "events": len(topics.get(lt.EVENT, [])),
        "ctg_maps": len(topics.get(lt.MAP, [])),
        "min_clearance": clearances(topics),
        "clearance": clear,
        "clearance_breaches": clear["deep_breaches"] if clear is not None else 0,
        "wall_limited_solves": wall_limited_solves(topics.get(lt.STEP, [])),
        "legs": leg_rows,
        "lower_bound_s": bound_total if known else None,
        "time_ratio": (sum(r["duration_s"] for r in known) / bound_total) if bound_total else None,
        "max_time_ratio": max(ratios) if ratios else None,
        "limits": limits,
        "max_limit_ratio": limits["max_limit_ratio"] if limits is not None else None,
        "incursions": len(incs),
        "incursion_list": incs[:100],
        "solve_time_s": _stats(times),
        "step_latency_s": _stats(latency),
        "step_period_s": period_s,
        "steps_over_period": sum(1 for v in latency if v > period_s),
        "model_size": model_sizes(steps),
        "wall_time_s": wall_time_s,
        "real_time_factor": (mission_time / wall_time_s) if wall_time_s else None,
        "seed": meta.get("seed"),
        "solver": meta.get("solver"),
        "planner": _planner(params),
        "versions": {k: meta[k] for k in ("ctgplan", "ortools", "python") if k in meta},
        "truncated": truncated,
        "sensor": sensing(topics.get(lt.EVENT, []), sensor),
    }
    return summary


def sensing(events: list[dict[str, Any]], sensor: dict[str, Any] | None) -> dict[str, Any] | None:
    """With a sensor: when each building entered the planner's world, the CTG maps its
    sightings made the planner compute again, and the sensor as flown."""
    if sensor is None:
        return None
    first: dict[str, float] = {}
    replans = 0
    for m in events:
        if m.get("seen"):
            for name in m["seen"]:
                first.setdefault(name, float(m["t_s"]))
            replans += len(m.get("maps_dropped", []))
    return {"range_ft": sensor.get("range_ft"), "first_seen_s": first, "seen": len(first),
            "replans": replans, "sensor": sensor}
