"""The flight's decisions as log lines, for ``-v`` and ``-vv`` (logger ``ctgplan.fly``).

``-v`` (INFO): one line per planning step (phase, waypoint, task, local goal,
speed bound, status and solve time, command, fallback) and every event,
transition, CTG map, incursion and the outcome. ``-vv`` (DEBUG): also one
line per solve (formulation, status, objective, model size, times).
"""

from __future__ import annotations

import logging

import numpy as np

from ...planner.records import (
    EventRecord,
    IncursionRecord,
    LegRecord,
    MapRecord,
    Outcome,
    Record,
    StepRecord,
    TransitionRecord,
)

LOG = logging.getLogger("ctgplan.fly")


def _xyz(v: np.ndarray | None) -> str:
    return "-" if v is None else "(" + ", ".join(f"{float(c):.1f}" for c in v) + ")"


def step_line(r: StepRecord) -> str:
    """``t=12 s leg W1 go goal (..) bound 74.0 ft/s: optimal 0.031 s; command (..)``"""
    solves = ", ".join(f"{s.status} {s.wall_solve_s:.3f} s" for s in r.solves) or "no solve"
    bound = "-" if r.speed_bound_fps is None else f"{r.speed_bound_fps:.1f} ft/s"
    fallback = f"; FALLBACK {r.fallback}: {r.message}" if r.fallback else ""
    return (f"t={r.t_s:g} s {r.phase} {r.waypoint or '-'} {r.task} goal {_xyz(r.goal_ft)} "
            f"bound {bound}: {solves}; command {_xyz(r.command)} ft/s^2{fallback}")


def log_record(r: Record) -> None:
    """Log one closed-loop record at its level (nothing is formatted when it is not shown)."""
    if isinstance(r, StepRecord):
        if LOG.isEnabledFor(logging.INFO):
            LOG.info(step_line(r))
        if LOG.isEnabledFor(logging.DEBUG):
            for s in r.solves:
                LOG.debug(f"  {s.formulation}: {s.status}, objective {s.objective:.6g}, "
                          f"{s.n_vars} vars ({s.n_binaries} binary), {s.n_rows} rows, "
                          f"hinted {s.hinted}, build {s.wall_build_s:.3f} s, solve {s.wall_solve_s:.3f} s"
                          + (f": {s.message}" if s.message else ""))
    elif isinstance(r, TransitionRecord):
        tr = r.transition
        LOG.info(f"t={r.t_s:g} s {tr.kind} {tr.name}" + (f": {tr.detail}" if tr.detail else ""))
    elif isinstance(r, EventRecord):
        dropped = f" (maps dropped: {', '.join(r.maps_dropped)})" if r.maps_dropped else ""
        LOG.info(f"t={r.t_s:g} s event: {r.description}{dropped}")
    elif isinstance(r, MapRecord):
        n = r.note
        LOG.info(f"t={r.t_s:g} s CTG map of {n.waypoint} ({n.reason}): {n.n_nodes} nodes, "
                 f"{n.n_arcs} arcs, {n.wall_time_s:.2f} s")
    elif isinstance(r, LegRecord):
        LOG.info(f"t={r.t_s:g} s leg to {r.waypoint}: lower bound {r.bound.bound_s:.1f} s "
                 f"({r.bound.path_ft:.0f} ft the shortest way)")
    elif isinstance(r, IncursionRecord):
        inc = r.incursion
        LOG.info(f"t={inc.at_s:g} s incursion into {inc.kind} {inc.obstacle} "
                 f"({inc.clearance_ft:.1f} ft)")
    elif isinstance(r, Outcome):
        LOG.info(f"t={r.t_s:g} s {r.status}" + (f": {r.reason}" if r.reason else ""))
