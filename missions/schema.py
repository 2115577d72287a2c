"""The mission file schema: pydantic models that mirror the YAML one to one.

These models only check shape, types and ranges; ``loader.py`` turns a valid
file into the resolved :class:`~ctgplan.missions.model.Mission` (local feet)
and adds the checks that need the whole file (duplicate names, references,
files on disk). Every model forbids unknown keys and NaN.

See ``missions/SCHEMA.md`` for the user-facing description of each field.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .model import AltRef, LandingMode, TakeoffMode, WaypointType

Lat = Annotated[float, Field(ge=-90.0, le=90.0, description="latitude, degrees")]
Lon = Annotated[float, Field(ge=-180.0, le=180.0, description="longitude, degrees")]
# Bounds a user can understand (SCHEMA.md, "Bounds"): a local frame spans at most
# 1,000,000 ft (190 miles) each way, altitudes lie between the Dead Sea and the
# stratosphere, obstacles are at most 100,000 ft across; outside them nothing runs.
MAX_EXTENT_FT = 1_000_000.0
PositiveFt = Annotated[float, Field(gt=0.0, le=100_000.0)]
Coord = Annotated[float, Field(ge=-MAX_EXTENT_FT, le=MAX_EXTENT_FT)]
Alt = Annotated[float, Field(ge=-2_000.0, le=100_000.0)]
Heading = Annotated[float, Field(ge=-360.0, le=720.0)]
Name = Annotated[str, Field(min_length=1, max_length=200)]

WAYPOINT_TYPES_HELP = (f"expected a waypoint type {min(WaypointType)}-{max(WaypointType)} ("
                       + ", ".join(f"{int(t)} {t.label}" for t in WaypointType) + ")")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class _Positioned(_Model):
    """A horizontal position: ``lat``/``lon`` (degrees) or ``north_ft``/``east_ft``."""

    lat: Lat | None = None
    lon: Lon | None = None
    north_ft: Coord | None = None
    east_ft: Coord | None = None

    @model_validator(mode="after")
    def _one_position(self) -> _Positioned:
        geo = (self.lat is not None, self.lon is not None)
        local = (self.north_ft is not None, self.east_ft is not None)
        if any(geo) and any(local):
            raise ValueError("give either lat/lon or north_ft/east_ft, not both")
        if geo == (True, False) or geo == (False, True):
            raise ValueError("lat and lon go together: one of them is missing")
        if local == (True, False) or local == (False, True):
            raise ValueError("north_ft and east_ft go together: one of them is missing")
        if not any(geo) and not any(local):
            raise ValueError("missing position: give lat/lon or north_ft/east_ft")
        return self

    @property
    def is_geographic(self) -> bool:
        return self.lat is not None


class RawOrigin(_Model):
    lat: Lat
    lon: Lon


class RawTerrain(_Model):
    file: str | None = None
    flat_alt_ft: Alt | None = None
    vertical_units: Literal["m", "ft"] | None = None
    sea_level_floor: bool | None = None

    @model_validator(mode="after")
    def _file_or_flat(self) -> RawTerrain:
        if self.file is not None and self.flat_alt_ft is not None:
            raise ValueError("give either file (a DEM) or flat_alt_ft (flat ground), not both")
        if self.file is None and self.vertical_units is not None:
            raise ValueError("vertical_units applies to a terrain file only")
        if self.file is None and self.sea_level_floor is not None:
            raise ValueError("sea_level_floor applies to a terrain file only")
        return self


class RawStart(_Positioned):
    alt_ft: Alt = 0.0
    alt_ref: AltRef = AltRef.AGL


class RawWaypoint(_Positioned):
    name: Name
    type: int
    alt_ft: Alt
    alt_ref: AltRef = AltRef.AGL

    @field_validator("type", mode="before")
    @classmethod
    def _type(cls, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value not in set(WaypointType):
            raise ValueError(WAYPOINT_TYPES_HELP)
        return value


class RawBuilding(_Positioned):
    name: Name
    length_ft: PositiveFt
    width_ft: PositiveFt
    height_ft: PositiveFt
    heading_deg: Heading = 0.0


class RawNoFlyZone(_Positioned):
    name: Name
    radius_ft: PositiveFt


class RawMove(_Positioned):
    name: Name
    alt_ft: Alt | None = None
    alt_ref: AltRef | None = None


class RawInsert(_Model):
    waypoint: RawWaypoint
    before: Name | None = None


EVENT_ACTIONS = ("add_building", "add_no_fly_zone", "remove_obstacle", "move_waypoint",
                 "insert_waypoint", "delete_waypoint", "set_parameters", "stop_planner",
                 "launch_planner")


class RawEvent(_Model):
    at_s: Annotated[float, Field(ge=0.0, le=604_800.0)]
    add_building: RawBuilding | None = None
    add_no_fly_zone: RawNoFlyZone | None = None
    remove_obstacle: Name | None = None
    move_waypoint: RawMove | None = None
    insert_waypoint: RawInsert | None = None
    delete_waypoint: Name | None = None
    set_parameters: dict[str, Any] | None = None
    stop_planner: bool | None = None
    launch_planner: bool | None = None

    @model_validator(mode="after")
    def _one_action(self) -> RawEvent:
        given = [a for a in EVENT_ACTIONS if getattr(self, a) not in (None, False)]
        if len(given) != 1:
            raise ValueError(f"an event needs exactly one action of {', '.join(EVENT_ACTIONS)}; "
                             f"got {len(given)}" + (f" ({', '.join(given)})" if given else ""))
        return self

    @property
    def action_name(self) -> str:
        return next(a for a in EVENT_ACTIONS if getattr(self, a) not in (None, False))


class RawMission(_Model):
    name: Name
    description: str = ""
    origin: RawOrigin | None = None
    terrain: RawTerrain = RawTerrain()
    vehicle: Name = "renegade"
    start: RawStart
    buildings: list[RawBuilding] = []
    no_fly_zones: list[RawNoFlyZone] = []
    takeoff: TakeoffMode = TakeoffMode.NONE
    waypoints: Annotated[list[RawWaypoint], Field(min_length=1)]
    landing: LandingMode = LandingMode.NONE
    events: list[RawEvent] = []
    planner: dict[str, Any] = {}


def expected(msg: str) -> str:
    """A pydantic message phrased as what was expected."""
    if msg.startswith("Input should be a finite number"):
        return "expected a finite number, not NaN or infinity"
    if msg.startswith("Input should be "):
        rest = msg[len("Input should be "):]
        return "expected " + ("a value " if rest.startswith(("greater", "less")) else "") + rest
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return msg[0].lower() + msg[1:]


def all_field_names() -> set[str]:
    """Every key the schema knows, for "did you mean" hints."""
    models = (RawMission, RawOrigin, RawTerrain, RawStart, RawWaypoint, RawBuilding,
              RawNoFlyZone, RawMove, RawInsert, RawEvent)
    return {name for m in models for name in m.model_fields}
