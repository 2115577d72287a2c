"""The closed loop's records in the log's form: one flat JSON object per message.

The form is what a viewer can plot (Foxglove's and Lichtblick's JSON-schema
parser takes objects, numbers, strings, booleans and arrays of those, never
arrays of arrays nor ``null``): a state history is nine arrays of numbers
(:data:`STATE_COLUMNS`), a value that does not exist (no local waypoint, no
objective, a clearance with nothing to clear) is left out rather than written as
``null``, and every wall-clock measurement goes to ``/ctgplan/timing`` (so
every other topic is identical between two runs of one mission and seed).
Each message validates against its topic's schema (:mod:`.schemas`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...missions.geodesy import FT_PER_M
from ...planner.records import (
    EventRecord,
    IncursionRecord,
    LegRecord,
    MapRecord,
    Outcome,
    Record,
    Samples,
    SolveRecord,
    StepRecord,
    TransitionRecord,
)
from . import topics as lt

STATE_COLUMNS = ("north_ft", "east_ft", "alt_ft", "v_north_fps", "v_east_fps", "v_up_fps",
                 "a_north_fps2", "a_east_fps2", "a_up_fps2")
STATUS_CODES = {"optimal": 0, "feasible": 1, "infeasible": 2, "no_solution": 3, "abnormal": 4}
FORMULATIONS = ("single_goal", "multi_waypoint", "contour", "terrain_fit", "obstacle_baseline")
CLEARANCES = ("building_ft", "zone_ft", "terrain_ft")


def _finite(v: Any) -> float | None:
    x = float(v)
    return x if math.isfinite(x) else None


def _numbers(a: Any) -> list[float] | None:
    """A list of finite floats, or None when any value is not finite."""
    arr = np.asarray(a, float).ravel()
    return arr.tolist() if np.isfinite(arr).all() else None


def _compact(d: dict[str, Any]) -> dict[str, Any]:
    """``d`` without its None values (absent, not null)."""
    return {k: v for k, v in d.items() if v is not None}


def columns(states: Any) -> dict[str, list[float]]:
    """An (n, 9) state history as nine arrays named by :data:`STATE_COLUMNS`."""
    x = np.asarray(states, float).reshape(-1, 9)
    return {name: x[:, i].tolist() for i, name in enumerate(STATE_COLUMNS)}


def rows(m: Mapping[str, Any]) -> np.ndarray:
    """The (n, 9) state history held as :data:`STATE_COLUMNS` in ``m``."""
    if not m or STATE_COLUMNS[0] not in m:
        return np.zeros((0, 9))
    return np.column_stack([np.asarray(m[c], float) for c in STATE_COLUMNS])


def clearance(m: Mapping[str, Any], key: str) -> np.ndarray:
    """A state message's clearance samples; absent (nothing to clear) reads as +inf,
    terrain absent (off the DEM) as -inf."""
    n = len(m["t_s"])
    if key in m:
        return np.asarray(m[key], float)
    return np.full(n, -np.inf if key == "terrain_ft" else np.inf)


# -- one function per record ------------------------------------------------------------------
def state_message(r: Samples) -> dict[str, Any]:
    wind = np.asarray(r.wind_fps, float).reshape(-1, 2)
    x = np.asarray(r.states, float)
    out: dict[str, Any] = {"t_s": np.asarray(r.t_s, float).tolist(), "phase": r.phase, **columns(x),
                           "speed_h_fps": np.hypot(x[:, 3], x[:, 4]).tolist(),
                           "command_fps2": np.asarray(r.command, float).tolist(),
                           "wind_north_fps": wind[:, 0].tolist(), "wind_east_fps": wind[:, 1].tolist()}
    for key in CLEARANCES:
        out[key] = _numbers(getattr(r, key))
    if r.saturated is not None:
        out["saturated"] = np.asarray(r.saturated, int).tolist()
    return _compact(out)


def truth_messages(r: Samples, lat_deg: Any, lon_deg: Any) -> list[dict[str, Any]]:
    """One message per truth sample, scalar fields in ft and in the viewers' units (degrees,
    m, m/s), so a Plot panel draws speed, height and acceleration at the full rate."""
    x = np.asarray(r.states, float).reshape(-1, 9)
    speed_h = np.hypot(x[:, 3], x[:, 4])
    accel_h = np.hypot(x[:, 6], x[:, 7])
    agl = np.asarray(r.terrain_ft, float)
    out = []
    for k, t in enumerate(np.asarray(r.t_s, float)):
        m = {"t_s": float(t), "phase": r.phase, "north_ft": x[k, 0], "east_ft": x[k, 1],
             "alt_ft": x[k, 2], "agl_ft": _finite(agl[k]) if k < len(agl) else None,
             "speed_h_fps": speed_h[k], "speed_z_fps": x[k, 5], "accel_h_fps2": accel_h[k],
             "accel_z_fps2": x[k, 8], "lat_deg": float(lat_deg[k]), "lon_deg": float(lon_deg[k]),
             "alt_m": x[k, 2] / FT_PER_M, "speed_h_mps": speed_h[k] / FT_PER_M,
             "speed_z_mps": x[k, 5] / FT_PER_M, "accel_h_mps2": accel_h[k] / FT_PER_M}
        if m["agl_ft"] is not None:
            m["agl_m"] = m["agl_ft"] / FT_PER_M
        out.append(_compact({k2: (float(v) if isinstance(v, np.floating) else v) for k2, v in m.items()}))
    return out


def solve_message(s: SolveRecord) -> dict[str, Any]:
    return _compact({"formulation": s.formulation, "status": s.status,
                     "status_code": STATUS_CODES.get(s.status, STATUS_CODES["abnormal"]),
                     "solver": s.solver, "objective": _finite(s.objective),
                     "arrival_step": s.arrival_step, "n_vars": s.n_vars, "n_binaries": s.n_binaries,
                     "n_rows": s.n_rows, "iterations": s.iterations, "hinted": s.hinted,
                     "message": s.message})


def step_message(r: StepRecord, truth: np.ndarray | None = None, agl_ft: float | None = None,
                 waypoint_ft: Sequence[float] | None = None) -> dict[str, Any]:
    """A planning step; ``truth`` (9,) and ``agl_ft``: the flown state at ``r.t_s``, and
    ``waypoint_ft`` the leg's waypoint, for the plottable speeds and distances."""
    last = r.solves[-1] if r.solves else None
    out: dict[str, Any] = {
        "t_s": float(r.t_s), "phase": r.phase, "waypoint": r.waypoint, "task": r.task,
        "predicted": np.asarray(r.predicted, float).tolist(),
        "goal_ft": None if r.goal_ft is None else np.asarray(r.goal_ft, float).tolist(),
        "speed_bound_fps": None if r.speed_bound_fps is None else _finite(r.speed_bound_fps),
        "plan": None if r.plan_states is None else columns(r.plan_states),
        "solves": [solve_message(s) for s in r.solves],
        "command_fps2": np.asarray(r.command, float).tolist(),
        "fallback": r.fallback, "message": r.message,
        "disturbance_fps2": None if r.disturbance_fps2 is None
        else np.asarray(r.disturbance_fps2, float).tolist(),
        "damp_first": r.damp_first,
        "wind_error_fps": None if r.wind_error_fps is None else _finite(r.wind_error_fps),
        "status": None if last is None else last.status,
        "status_code": None if last is None else STATUS_CODES.get(last.status, 4),
        "objective": None if last is None else _finite(last.objective)}
    if truth is not None:
        out["speed_h_fps"] = float(np.hypot(truth[3], truth[4]))
        out["speed_z_fps"] = float(abs(truth[5]))
        out["agl_ft"] = None if agl_ft is None else _finite(agl_ft)
        if waypoint_ft is not None:
            out["distance_to_waypoint_ft"] = float(np.linalg.norm(truth[:3] - np.asarray(waypoint_ft)))
        if r.goal_ft is not None:
            out["distance_to_goal_ft"] = float(np.linalg.norm(truth[:3] - np.asarray(r.goal_ft)))
    return _compact(out)


def step_timing(r: StepRecord) -> dict[str, Any]:
    """The wall-clock side of a step: its total and parts, per solve and per formulation."""
    per: dict[str, dict[str, float]] = {}
    for s in r.solves:
        f = per.setdefault(s.formulation, {"build_s": 0.0, "solve_s": 0.0})
        f["build_s"] += s.wall_build_s
        f["solve_s"] += s.wall_solve_s
    return {"t_s": float(r.t_s), "source": "step",
            "total_s": float(r.wall_total_s), "maps_s": float(r.wall_maps_s),
            "task_s": float(r.wall_task_s), "ahead_s": float(r.wall_ahead_s),
            "build_s": float(sum(s.wall_build_s for s in r.solves)),
            "solve_s": float(sum(s.wall_solve_s for s in r.solves)),
            "solves": [{"formulation": s.formulation, "build_s": s.wall_build_s,
                        "solve_s": s.wall_solve_s} for s in r.solves],
            "formulations": per}


def record_message(r: Record) -> tuple[str, dict[str, Any], dict[str, Any] | None]:
    """Topic, message and (or None) timing message of a record other than a step's."""
    if isinstance(r, Samples):
        return lt.STATE, state_message(r), None
    if isinstance(r, EventRecord):
        return lt.EVENT, {"t_s": r.t_s, "description": r.description,
                          "maps_dropped": list(r.maps_dropped),
                          **({"seen": list(r.seen)} if r.seen else {})}, None
    if isinstance(r, TransitionRecord):
        tr = r.transition
        return lt.TRANSITION, {"t_s": r.t_s, "transition": {"kind": tr.kind, "name": tr.name,
                                                            "detail": tr.detail}}, None
    if isinstance(r, LegRecord):
        b = r.bound
        return lt.LEG, {"t_s": r.t_s, "waypoint": r.waypoint, "bound": _compact({
            "bound_s": _finite(b.bound_s), "path_ft": _finite(b.path_ft),
            "horizontal_s": _finite(b.horizontal_s), "vertical_s": _finite(b.vertical_s),
            "takeoff_s": _finite(b.takeoff_s),
            "free_entry_s": None if b.free_entry_s is None else _finite(b.free_entry_s),
            "entry_speed_fps": None if b.entry_speed_fps is None else _finite(b.entry_speed_fps)})}, None
    if isinstance(r, MapRecord):
        n = r.note
        return (lt.MAP, {"t_s": r.t_s, "note": _compact({
            "waypoint": n.waypoint, "reason": n.reason, "n_nodes": n.n_nodes, "n_arcs": n.n_arcs,
            "from_ft": None if n.from_ft is None else list(n.from_ft),
            "margin_ft": None if n.margin_ft is None else float(n.margin_ft),
            "ahead": n.background or None})},
                {"t_s": r.t_s, "source": "map", "map_s": n.wall_time_s, "waypoint": n.waypoint})
    if isinstance(r, IncursionRecord):
        i = r.incursion
        return lt.INCURSION, {"t_s": i.at_s, "incursion": _compact({
            "at_s": i.at_s, "kind": i.kind, "obstacle": i.obstacle,
            "clearance_ft": _finite(i.clearance_ft),
            "position_ft": [float(v) for v in i.position_ft]})}, None
    if isinstance(r, Outcome):
        return lt.OUTCOME, {"status": r.status, "t_s": r.t_s, "reason": r.reason}, None
    raise TypeError(f"no log form for {type(r).__name__}")
