"""The mission file schema: pydantic models that mirror the YAML one to one.

These models only check shape, types and ranges; ``loader.py`` turns a valid
file into the resolved :class:`~ctgplan.missions.model.Mission` (local feet)
and adds the checks that need the whole file (duplicate names, references,
files on disk). Every model forbids unknown keys and NaN.

The user-facing description of each field: ``docs/guide/mission-files.md`` and the
reference generated from these models (``ctgplan schema``, ``make docs``).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, ClassVar, Literal

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field, field_validator, model_validator

from .model import AltRef, LandingMode, TakeoffMode, WaypointType

Lat = Annotated[float, Field(ge=-90.0, le=90.0, description="latitude, degrees")]
Lon = Annotated[float, Field(ge=-180.0, le=180.0, description="longitude, degrees")]
# Bounds a user can understand (docs/guide/mission-files.md, "Bounds and limits"): a local frame spans at most
# 1,000,000 ft (190 miles) each way, altitudes lie between the Dead Sea and the
# stratosphere, obstacles are at most 100,000 ft across; outside them nothing runs.
MAX_EXTENT_FT = 1_000_000.0
PositiveFt = Annotated[float, Field(gt=0.0, le=100_000.0)]
Coord = Annotated[float, Field(ge=-MAX_EXTENT_FT, le=MAX_EXTENT_FT)]
Alt = Annotated[float, Field(ge=-2_000.0, le=100_000.0)]
Heading = Annotated[float, Field(ge=-360.0, le=720.0)]
Name = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f-\x9f]*$")]  # no control characters
FileName = Annotated[str, Field(min_length=1, max_length=4096, pattern=r"^[^\x00-\x1f\x7f-\x9f]*$")]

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
    file: FileName | None = None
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


FtPair = tuple[Coord, Coord]                      # [north_ft, east_ft]
LatLonPair = tuple[Lat, Lon]                      # [lat, lon]
FtRing = Annotated[list[FtPair], Field(min_length=3, max_length=20_000)]
LatLonRing = Annotated[list[LatLonPair], Field(min_length=3, max_length=20_000)]
Holes = Annotated[list[Annotated[list[tuple[Coord, Coord]], Field(min_length=3, max_length=20_000)]],
                  Field(max_length=1_000)]


class _Shaped(_Positioned):
    """A position-and-size shape (rectangle, circle) or a polygon ``outline_ft``/``outline_latlon``."""

    outline_ft: FtRing | None = None
    outline_latlon: LatLonRing | None = None
    holes: Holes = []          # rings in the outline's units

    SIZE_KEYS: ClassVar[tuple[str, ...]] = ()

    @model_validator(mode="before")
    @classmethod
    def _outline_or_shape(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not ({"outline_ft", "outline_latlon"} & set(data)):
            return data
        if "outline_ft" in data and "outline_latlon" in data:
            raise ValueError("give either outline_ft or outline_latlon, not both")
        extra = [k for k in ("lat", "lon", "north_ft", "east_ft", "heading_deg", *cls.SIZE_KEYS)
                 if k in data]
        if extra:
            raise ValueError(f"an outline sets the shape and position: drop {', '.join(extra)}")
        return {**data, "north_ft": 0.0, "east_ft": 0.0}   # placeholders: the outline decides

    @model_validator(mode="after")
    def _holes_need_outline(self) -> _Shaped:
        if self.holes and not self.has_outline:
            raise ValueError("holes go with outline_ft or outline_latlon")
        return self

    @property
    def has_outline(self) -> bool:
        return self.outline_ft is not None or self.outline_latlon is not None

    @property
    def is_geographic(self) -> bool:
        return self.outline_latlon is not None or (not self.has_outline and self.lat is not None)


class RawBuilding(_Shaped):
    name: Name
    length_ft: PositiveFt | None = None
    width_ft: PositiveFt | None = None
    height_ft: PositiveFt
    heading_deg: Heading = 0.0

    SIZE_KEYS = ("length_ft", "width_ft")

    @model_validator(mode="after")
    def _rectangle(self) -> RawBuilding:
        if not self.has_outline and (self.length_ft is None or self.width_ft is None):
            raise ValueError("a building is a rectangle (length_ft and width_ft) or a polygon "
                             "(outline_ft or outline_latlon)")
        return self


class _CircleOrPolygon(_Shaped):
    """A circle (position and ``radius_ft``) or a polygon; ``WHAT`` names it in errors."""

    WHAT: ClassVar[str] = ""
    SIZE_KEYS = ("radius_ft",)
    radius_ft: float | None = None

    @model_validator(mode="after")
    def _circle(self) -> _CircleOrPolygon:
        if not self.has_outline and self.radius_ft is None:
            raise ValueError(f"{self.WHAT} is a circle (radius_ft) or a polygon "
                             "(outline_ft or outline_latlon)")
        return self


class RawNoFlyZone(_CircleOrPolygon):
    WHAT = "a no-fly zone"
    name: Name
    radius_ft: PositiveFt | None = None


class RawArea(_CircleOrPolygon):
    """One shape of the operating area: a circle or a polygon (no name)."""

    WHAT = "an operating area"
    radius_ft: Annotated[float, Field(gt=0.0, le=MAX_EXTENT_FT)] | None = None


class RawObstacleFile(_Model):
    """A GeoJSON file of buildings or no-fly zones (``missions/geojson.py``)."""

    file: FileName
    kind: Literal["buildings", "no_fly_zones"]
    storey_height_ft: PositiveFt = 10.0
    default_height_ft: PositiveFt = 30.0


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


class RawSensor(_Model):
    """An onboard sensor (vision, radar): buildings enter the planner's world as it sees them."""

    range_ft: PositiveFt
    fov_h_deg: Annotated[float, Field(gt=0.0, le=360.0)] = 360.0
    fov_v_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 180.0
    update_s: Annotated[float, Field(gt=0.0, le=3_600.0)] = 1.0
    occlusion: bool = True
    delay_s: Annotated[float, Field(ge=0.0, le=3_600.0)] = 0.0
    miss_probability: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0
    known: Annotated[list[Name], Field(max_length=100_000)] = []
    braking: bool = True


class RawMission(_Model):
    name: Name
    description: str = ""
    origin: RawOrigin | None = None
    terrain: RawTerrain = RawTerrain()
    vehicle: Name = "renegade"
    start: RawStart
    buildings: list[RawBuilding] = []
    no_fly_zones: list[RawNoFlyZone] = []
    obstacle_files: Annotated[list[RawObstacleFile], Field(max_length=100)] = []
    operating_area: Annotated[list[RawArea], Field(max_length=100)] = []
    takeoff: TakeoffMode = TakeoffMode.NONE
    waypoints: Annotated[list[RawWaypoint], Field(min_length=1)]
    landing: LandingMode = LandingMode.NONE
    events: list[RawEvent] = []
    planner: dict[str, Any] = {}
    start_utc: AwareDatetime | None = None
    sensor: RawSensor | None = None

    @field_validator("start_utc")
    @classmethod
    def _epoch(cls, value: datetime | None) -> datetime | None:
        if value is not None and not datetime(1970, 1, 1, tzinfo=UTC) <= value <= datetime(2200, 1, 1, tzinfo=UTC):
            raise ValueError("expected an instant between 1970 and 2200")
        return value


def expected(msg: str) -> str:
    """A pydantic message phrased as what was expected."""
    if msg.startswith("Input should be a finite number"):
        return "expected a finite number, not NaN or infinity"
    if msg.startswith("Input should be "):
        rest = msg[len("Input should be "):]
        return "expected " + ("a value " if rest.startswith(("greater", "less")) else "") + rest
    if msg.startswith("List should have "):                 # "at least 3 items after validation, not 2"
        return "expected " + msg[len("List should have "):].replace(" after validation, not", ", got")
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return msg[0].lower() + msg[1:]


def all_field_names() -> set[str]:
    """Every key the schema knows, for "did you mean" hints."""
    models = (RawMission, RawOrigin, RawTerrain, RawStart, RawWaypoint, RawBuilding,
              RawNoFlyZone, RawArea, RawObstacleFile, RawMove, RawInsert, RawEvent)
    return {name for m in models for name in m.model_fields}
