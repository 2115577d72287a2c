"""The resolved mission: frozen dataclasses in the local frame, feet and seconds.

A mission file is parsed once (``missions.loader.load_mission``) into these
types; everything downstream (terrain, planner, reports) reads only them.
Horizontal positions are local feet (x = ``north_ft``, y = ``east_ft``);
altitudes keep their reference (MSL or AGL) until the terrain layer resolves
AGL against the ground.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .geodesy import LocalFrame
from .names import WaypointType
from .params import Params


class AltRef(StrEnum):
    MSL = "msl"
    AGL = "agl"


Ring = tuple[tuple[float, float], ...]   # (north_ft, east_ft) vertices, not repeated at the end
PolygonRings = tuple[Ring, ...]          # the exterior ring first, then its holes
Outline = tuple[PolygonRings, ...]       # one or more polygons (a MultiPolygon)


class TakeoffMode(StrEnum):
    NONE = "none"
    NORMAL = "normal"
    FAST = "fast"


class LandingMode(StrEnum):
    NONE = "none"
    NORMAL = "normal"
    FAST = "fast"


@dataclass(frozen=True)
class Start:
    north_ft: float
    east_ft: float
    alt_ft: float
    alt_ref: AltRef


@dataclass(frozen=True)
class Waypoint:
    name: str
    type: WaypointType
    north_ft: float
    east_ft: float
    alt_ft: float
    alt_ref: AltRef


@dataclass(frozen=True)
class Building:
    """A prism standing on the ground: a rotated rectangle, or an extruded polygon.

    Rectangle (``outline`` None): ``length_ft`` runs along ``heading_deg``
    (clockwise from north), ``width_ft`` across it; ``height_ft`` is above the
    ground at its centre (``north_ft``, ``east_ft``).

    Polygon (``outline`` given, possibly non-convex, with holes, several
    parts): the footprint is the outline; ``height_ft`` is above the lowest
    ground under it (OpenStreetMap's ``height``); ``north_ft``/``east_ft`` is a
    point inside it and length/width/heading its minimum rotated rectangle,
    for what needs a box (labels, the obstacle MILP's faces).
    """

    name: str
    north_ft: float
    east_ft: float
    length_ft: float
    width_ft: float
    height_ft: float
    heading_deg: float = 0.0
    outline: Outline | None = None


@dataclass(frozen=True)
class NoFlyZone:
    """A circle, or a polygon (``outline``), barring the whole column of air above it.

    For a polygon, ``north_ft``/``east_ft`` is a point inside it and
    ``radius_ft`` the radius around that point that holds the whole polygon.
    """

    name: str
    north_ft: float
    east_ft: float
    radius_ft: float
    outline: Outline | None = None


OUTSIDE_AREA = "outside the operating area"     # the name of the zone around it


@dataclass(frozen=True)
class TerrainSource:
    """Where the ground comes from: a DEM file, or flat ground at ``flat_alt_ft``."""

    path: Path | None = None
    flat_alt_ft: float = 0.0
    vertical_units: str | None = None  # "m" or "ft"; None -> from the file (default m)
    sea_level_floor: bool = True       # heights below 0 ft MSL are sea: the ground is the surface


@dataclass(frozen=True)
class AddBuilding:
    building: Building


@dataclass(frozen=True)
class AddNoFlyZone:
    zone: NoFlyZone


@dataclass(frozen=True)
class RemoveObstacle:
    name: str


@dataclass(frozen=True)
class MoveWaypoint:
    name: str
    north_ft: float
    east_ft: float
    alt_ft: float | None = None
    alt_ref: AltRef | None = None


@dataclass(frozen=True)
class InsertWaypoint:
    waypoint: Waypoint
    before: str | None = None  # None -> append at the end


@dataclass(frozen=True)
class DeleteWaypoint:
    name: str


@dataclass(frozen=True)
class SetParameters:
    overrides: Mapping[str, Any]


@dataclass(frozen=True)
class StopPlanner:
    pass


@dataclass(frozen=True)
class LaunchPlanner:
    pass


EventAction = (AddBuilding | AddNoFlyZone | RemoveObstacle | MoveWaypoint | InsertWaypoint
               | DeleteWaypoint | SetParameters | StopPlanner | LaunchPlanner)


@dataclass(frozen=True)
class Event:
    at_s: float
    action: EventAction


@dataclass(frozen=True)
class Sensor:
    """An onboard sensor (thesis §5.2): the buildings not ``known`` enter the planner's world
    when it sees them. No-fly zones and the operating area are charted: always known.

    ``range_ft`` around the vehicle; ``fov_h_deg`` centred on the direction of flight (360:
    all round), ``fov_v_deg`` centred on the horizontal; a look every ``update_s``; with
    ``occlusion`` a building is seen only where a straight line from the vehicle reaches
    its wall or roof past every other building and the terrain; a sighting reaches the
    planner ``delay_s`` later; each look misses each building with ``miss_probability``
    (seeded by the flight's seed). ``braking``: the plans' speed is bounded by stopping
    inside the sensed range (the clearance kept), after the lag, the look period and the
    delay.
    """

    range_ft: float
    fov_h_deg: float = 360.0
    fov_v_deg: float = 180.0
    update_s: float = 1.0
    occlusion: bool = True
    delay_s: float = 0.0
    miss_probability: float = 0.0
    known: tuple[str, ...] = ()
    braking: bool = True


@dataclass(frozen=True)
class Mission:
    name: str
    file: Path | None
    frame: LocalFrame
    terrain: TerrainSource
    vehicle: str
    start: Start
    buildings: tuple[Building, ...]
    no_fly_zones: tuple[NoFlyZone, ...]
    waypoints: tuple[Waypoint, ...]
    takeoff: TakeoffMode
    landing: LandingMode
    events: tuple[Event, ...]
    params: Params
    description: str = ""
    notes: tuple[str, ...] = ()          # load-time warnings (defaulted heights, ...)
    obstacle_files: tuple[Path, ...] = ()   # the GeoJSON files read, in the file's order
    operating_area: Outline | None = None   # outside it everything is blocked (a geofence)
    start_utc: datetime | None = None       # the real instant the flight starts at (log times)
    sensor: Sensor | None = None            # None: every obstacle known from the start

    def waypoint(self, name: str) -> Waypoint:
        for wp in self.waypoints:
            if wp.name == name:
                return wp
        raise KeyError(name)

    def waypoint_index(self, name: str) -> int:
        return [wp.name for wp in self.waypoints].index(name)


def frozen_mapping(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """A read-only deep copy of a YAML mapping (for event overrides)."""
    return MappingProxyType({k: frozen_mapping(v) if isinstance(v, Mapping) else v
                             for k, v in data.items()})
