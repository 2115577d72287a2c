"""Scripted events (thesis §4.3.1, dynamic changes) applied to a world.

``apply_event`` returns the new world and a :class:`Change` that says what the
sequencer and the CTG cache must react to: the footprints of obstacles that
appeared or disappeared (maps whose window they touch are recomputed), the
waypoint list edits (the sequencer keeps its place), new parameters, or a
stop/launch of the planner.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import shapely

from ..missions.errors import CtgplanError, InputError
from ..missions.model import (
    AddBuilding,
    AddNoFlyZone,
    DeleteWaypoint,
    Event,
    InsertWaypoint,
    LaunchPlanner,
    MoveWaypoint,
    RemoveObstacle,
    SetParameters,
    StopPlanner,
    Waypoint,
)
from ..missions.params import apply_overrides
from ..terrain.obstacles import Environment, building_footprint, zone_footprint
from ..terrain.world import World


@dataclass(frozen=True)
class Change:
    kind: str                                      # obstacles | waypoints | parameters | planner
    description: str
    footprints: tuple[shapely.Polygon, ...] = ()   # obstacles added or removed
    inserted_at: int | None = None                 # waypoint index inserted
    deleted_at: int | None = None                  # waypoint index deleted
    stop: bool = False
    launch: bool = False


def describe(event: Event) -> str:
    a = event.action
    if isinstance(a, AddBuilding):
        return f"add building {a.building.name}"
    if isinstance(a, AddNoFlyZone):
        return f"add no-fly zone {a.zone.name}"
    if isinstance(a, RemoveObstacle):
        return f"remove obstacle {a.name}"
    if isinstance(a, MoveWaypoint):
        return f"move waypoint {a.name}"
    if isinstance(a, InsertWaypoint):
        return f"insert waypoint {a.waypoint.name}"
    if isinstance(a, DeleteWaypoint):
        return f"delete waypoint {a.name}"
    if isinstance(a, SetParameters):
        return "set parameters " + ", ".join(sorted(a.overrides))
    return "stop planner" if isinstance(a, StopPlanner) else "launch planner"


def apply_event(world: World, event: Event) -> tuple[World, Change]:
    a, m = event.action, world.mission
    text = describe(event)
    if isinstance(a, (AddBuilding, AddNoFlyZone, RemoveObstacle)):
        mission, prints = _obstacles(m, a)
        return _with(world, mission), Change("obstacles", text, prints)
    if isinstance(a, (MoveWaypoint, InsertWaypoint, DeleteWaypoint)):
        mission, ins, dele = _waypoints(m, a)
        return _with(world, mission), Change("waypoints", text, inserted_at=ins, deleted_at=dele)
    if isinstance(a, SetParameters):
        params, problems = apply_overrides(m.params, a.overrides)
        if params is None:      # checked when the mission was loaded; kept as a safety net
            raise InputError(f"event at {event.at_s} s: invalid parameters {problems}")
        return _with(world, replace(m, params=params)), Change("parameters", text)
    return world, Change("planner", text, stop=isinstance(a, StopPlanner),
                         launch=isinstance(a, LaunchPlanner))


def world_at(world: World, t_s: float) -> World:
    """The world as flown at ``t_s``: the mission's events due by then applied in the closed
    loop's order (an event that cannot be applied leaves the world as it was)."""
    for ev in sorted(world.mission.events, key=lambda e: e.at_s):
        if ev.at_s > t_s + 1e-9:
            break
        try:
            world, _ = apply_event(world, ev)
        except CtgplanError:
            break
    return world


def _with(world: World, mission) -> World:
    return World(mission, world.terrain, Environment.from_mission(mission, world.terrain))


def _obstacles(m, a):
    if isinstance(a, AddBuilding):
        return replace(m, buildings=m.buildings + (a.building,)), (building_footprint(a.building),)
    if isinstance(a, AddNoFlyZone):
        return replace(m, no_fly_zones=m.no_fly_zones + (a.zone,)), (zone_footprint(a.zone),)
    gone_b = [b for b in m.buildings if b.name == a.name]
    gone_z = [z for z in m.no_fly_zones if z.name == a.name]
    prints = tuple(building_footprint(b) for b in gone_b) + tuple(zone_footprint(z) for z in gone_z)
    return replace(m, buildings=tuple(b for b in m.buildings if b.name != a.name),
                   no_fly_zones=tuple(z for z in m.no_fly_zones if z.name != a.name)), prints


def _waypoints(m, a):
    wps = list(m.waypoints)
    names = [w.name for w in wps]
    if isinstance(a, MoveWaypoint):
        k = names.index(a.name)
        w = wps[k]
        wps[k] = Waypoint(w.name, w.type, a.north_ft, a.east_ft,
                          w.alt_ft if a.alt_ft is None else a.alt_ft,
                          w.alt_ref if a.alt_ref is None else a.alt_ref)
        return replace(m, waypoints=tuple(wps)), None, None
    if isinstance(a, InsertWaypoint):
        k = len(wps) if a.before is None else names.index(a.before)
        wps.insert(k, a.waypoint)
        return replace(m, waypoints=tuple(wps)), k, None
    k = names.index(a.name)
    del wps[k]
    return replace(m, waypoints=tuple(wps)), None, k


def without_buildings(world: World, names: set[str]) -> World:
    """``world`` with the buildings ``names`` left out (what a planner that has not seen them
    knows); the world itself when there are none."""
    if not names or not any(b.name in names for b in world.mission.buildings):
        return world
    m = world.mission
    return _with(world, replace(m, buildings=tuple(b for b in m.buildings if b.name not in names)))
