"""What the time plots share: the phases as bands, the events as marks, and the first
planned step against the truth (planned vs flown, per axis)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...planner.events import without_buildings
from ...terrain.world import World
from ..log import topics as lt
from .run_data import RunView

# the phases drawn as bands on every time plot, and their colours
BANDS = {"takeoff": "#b8e186", "landing": "#f1b6da", "hold": "#c6dbef"}


@dataclass(frozen=True)
class Span:
    name: str
    from_s: float
    until_s: float


def phase_spans(v: RunView) -> list[Span]:
    """The stretches of the flight in a banded phase (take-off, landing, hold), from the
    truth samples' phase."""
    out: list[Span] = []
    if not len(v.t):
        return out
    kind = np.array([next((b for b in BANDS if str(p).startswith(b)), "") for p in v.phase])
    change = np.flatnonzero(kind[1:] != kind[:-1]) + 1
    starts = np.r_[0, change]
    ends = np.r_[change, len(kind)]
    for a, b in zip(starts, ends):
        if kind[a]:
            out.append(Span(str(kind[a]), float(v.t[a]), float(v.t[min(b, len(v.t) - 1)])))
    return out


def event_marks(v: RunView) -> list[tuple[float, str]]:
    """(time, short text) of every scripted event the flight applied."""
    return [
        (float(m["t_s"]), str(m.get("description", "event"))[:60])
        for m in v.data.messages(lt.EVENT)
        if isinstance(m, dict) and "t_s" in m
    ]


def first_planned(v: RunView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, planned (n, 3), flown (n, 3)) north, east and altitude, ft: each step's first
    planned step (the plan's state one step after the one it starts from, the first the
    step's command decides) against the truth at that time."""
    t, planned = [], []
    for s in v.steps:
        plan = s.get("plan")
        if not isinstance(plan, dict) or len(plan.get("north_ft", [])) < 2:
            continue
        dt = _step_s(v)
        t.append(float(s["t_s"]) + 2 * dt)
        planned.append([plan["north_ft"][1], plan["east_ft"][1], plan["alt_ft"][1]])
    tt = np.asarray(t, float)
    keep = (tt >= v.t[0]) & (tt <= v.t[-1]) if len(v.t) else np.zeros(len(tt), bool)
    tt, p = tt[keep], np.asarray(planned, float).reshape(-1, 3)[keep]
    flown = np.column_stack([np.interp(tt, v.t, v.x[:, k]) for k in range(3)]) if len(tt) else np.zeros((0, 3))
    return tt, p, flown


def _step_s(v: RunView) -> float:
    return float(v.mission.params.milp.step_s) if v.mission is not None else 1.0


def first_seen(v: RunView) -> dict[str, float]:
    """With a sensor: when each building entered the planner's world (from the log's
    sightings); empty without one."""
    out: dict[str, float] = {}
    for m in v.data.messages(lt.EVENT):
        if isinstance(m, dict) and isinstance(m.get("seen"), list) and "t_s" in m:
            for name in m["seen"]:
                out.setdefault(str(name), float(m["t_s"]))
    return out


def known_at(v: RunView, world: World, t_s: float) -> World:
    """The planner's world at ``t_s``: ``world`` less the buildings a sensor had not seen by
    then (``world`` itself without a sensor)."""
    s = world.mission.sensor
    if s is None:
        return world
    seen = {name for name, t in first_seen(v).items() if t <= t_s + 1e-9}
    unseen = {b.name for b in world.mission.buildings} - set(s.known) - seen
    return without_buildings(world, unseen)
