"""The mission file as a JSON Schema (draft 2020-12), from the models that load it.

Editors that speak JSON Schema (VS Code's YAML extension, JetBrains, Neovim through
yaml-language-server) complete and check a mission with it: a first line

    # yaml-language-server: $schema=mission.schema.json

points at the file ``ctgplan schema`` writes. The mission's models
(:mod:`.schema`) give its structure, types and bounds; the ``planner:`` block and
``set_parameters`` events are the parameters of :mod:`.params`, each field
described by its class docstring's line (units are in the names: ``_ft``,
``_fps``, ``_s``). What a schema cannot say (a waypoint's altitude reference
against the terrain, a building's footprint given as a shape or an outline but
not both) ``ctgplan validate`` checks.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

from pydantic import TypeAdapter

from . import params as pm
from .names import WaypointType
from .schema import RawMission

DIALECT = "https://json-schema.org/draft/2020-12/schema"
_DOC_LINE = re.compile(r"^(\w+(?:\s*,\s*\w+)*):\s+(.*)$")


def field_docs(doc: str | None) -> dict[str, str]:
    """``name: text`` lines of a parameter class's docstring (a line may name several
    fields, ``a, b: text``; indented lines continue the text)."""
    out: dict[str, str] = {}
    names: list[str] = []
    for line in inspect.cleandoc(doc or "").splitlines():
        m = _DOC_LINE.match(line)
        if m:
            names = [n.strip() for n in m.group(1).split(",")]
            out.update({n: m.group(2).strip() for n in names})
        elif line.startswith(" ") and names:
            out.update({n: out[n] + " " + line.strip() for n in names})
        else:
            names = []
    return out


# what each mission-file field means (a name means the same in every item that has it)
MISSION_FIELDS = {
    "name": "unique name: the item's name in messages, logs and events",
    "description": "free text",
    "origin": "the local frame's origin (x north, y east, feet); default: the start, when it is in lat/lon",
    "terrain": "the ground: a DEM file (DTED or GeoTIFF) or flat ground at flat_alt_ft",
    "vehicle": "the vehicle's parameter set: renegade (built in) or a YAML file of vehicle parameters",
    "start": "where the flight starts (on the ground for a take-off, or in the air)",
    "buildings": "rotated rectangular prisms or polygons (courtyards as holes), standing on the ground",
    "no_fly_zones": "circles or polygons barred at every altitude",
    "obstacle_files": "GeoJSON files of buildings or no-fly zones (OpenStreetMap exports, ctgplan import-osm)",
    "operating_area": "circles and polygons: outside their union everything is blocked",
    "takeoff": "take-off before the first waypoint: none, normal (2 ft/s to 100 ft AGL) or fast",
    "waypoints": "the waypoints in order (types 0-7)",
    "landing": "landing after the last waypoint: none, normal or fast",
    "events": "scripted changes during the flight, each at its at_s",
    "planner": "planner parameters (any subset), merged over the vehicle's set",
    "start_utc": "the UTC instant of t = 0 in the log (ISO 8601 with a zone); default: the run's start",
    "lat": "latitude, degrees (WGS84); with lon, instead of north_ft/east_ft",
    "lon": "longitude, degrees (WGS84)",
    "north_ft": "north of the origin, ft; with east_ft, instead of lat/lon",
    "east_ft": "east of the origin, ft",
    "alt_ft": "altitude, ft, above the reference alt_ref",
    "alt_ref": "what alt_ft is measured from: agl (the ground under the point) or msl",
    "type": "waypoint type: 0 simple/hover, 1 urban/hover, 2 terrain/hover, 3 simple/transition, "
            "4 contour/hover, 5 contour/transition, 6 urban/transition, 7 terrain/transition",
    "file": "a file, relative to the mission file's folder",
    "flat_alt_ft": "flat ground at this altitude, ft MSL",
    "vertical_units": "the DEM's height unit when the file does not say (default m)",
    "sea_level_floor": "heights below 0 ft MSL are sea, flown as its surface (default true)",
    "outline_ft": "a polygon's outer ring, [north_ft, east_ft] corners",
    "outline_latlon": "a polygon's outer ring, [lat, lon] corners",
    "holes": "inner rings (courtyards), in the outline's units",
    "length_ft": "a rectangle's side along its heading, ft",
    "width_ft": "a rectangle's side across its heading, ft",
    "height_ft": "height above the ground, ft",
    "heading_deg": "the rectangle's length direction, degrees clockwise from north",
    "radius_ft": "a circle's radius, ft",
    "kind": "what the file's features are: buildings or no_fly_zones",
    "storey_height_ft": "height of one storey, for features with building:levels only",
    "default_height_ft": "height of a feature that says none",
    "waypoint": "the waypoint to insert",
    "before": "insert before this waypoint (default: at the end)",
    "at_s": "when the event applies, s of simulated time",
    "add_building": "a building that appears",
    "add_no_fly_zone": "a no-fly zone that appears",
    "remove_obstacle": "the name of a building or no-fly zone that disappears",
    "move_waypoint": "a waypoint's new position (and altitude)",
    "insert_waypoint": "a new waypoint",
    "delete_waypoint": "the name of a waypoint to drop",
    "stop_planner": "stop planning and hover where the vehicle is",
    "launch_planner": "resume planning after stop_planner",
    "sensor": "an onboard sensor: buildings not known enter the planner's world when it sees them",
    "range_ft": "how far the sensor sees, ft",
    "fov_h_deg": "horizontal field of view centred on the direction of flight, degrees (360: all round)",
    "fov_v_deg": "vertical field of view centred on the horizontal, degrees",
    "update_s": "time between two looks, s",
    "occlusion": "a building is seen only where a straight line from the vehicle reaches it",
    "delay_s": "time from a sighting to the planner's use of it, s",
    "miss_probability": "the chance that a look misses a building in sight (seeded)",
    "known": "the buildings the operator's map has from the start (names)",
    "braking": "bound the plans' speed by stopping inside the sensed range",
}


def _describe_mission(defs: dict[str, Any], top: dict[str, Any]) -> None:
    """Each mission-file field's description, where the models give none."""
    bodies = [top] + [b for n, b in defs.items() if n.startswith("Raw")]
    for body in bodies:
        for field, prop in body.get("properties", {}).items():
            if field in MISSION_FIELDS and "description" not in prop:
                prop["description"] = MISSION_FIELDS[field]


def _describe(defs: dict[str, Any]) -> None:
    """Each parameter field's description from its class docstring."""
    for name, body in defs.items():
        cls = getattr(pm, name, None)
        docs = field_docs(getattr(cls, "__doc__", None))
        for field, prop in body.get("properties", {}).items():
            if field in docs:
                prop["description"] = docs[field]
        if "description" in body:                       # the class's summary: its first line
            body["description"] = body["description"].strip().splitlines()[0]


def _required(*keys: str) -> dict[str, Any]:
    return {"required": list(keys)}


def _none_of(*keys: str) -> dict[str, Any]:
    return {"not": {"anyOf": [_required(k) for k in keys]}}


POSITION = {"oneOf": [_required("lat", "lon"), _required("north_ft", "east_ft")]}
PLACE_KEYS = ("lat", "lon", "north_ft", "east_ft")


def _shape(*size: str) -> dict[str, Any]:
    """A position-and-size shape, or an outline in ft or in lat/lon (exactly one of them)."""
    return {"oneOf": [
        {"allOf": [POSITION, _required(*size), _none_of("outline_ft", "outline_latlon")]},
        {**_required("outline_ft"), **_none_of(*PLACE_KEYS, *size, "outline_latlon")},
        {**_required("outline_latlon"), **_none_of(*PLACE_KEYS, *size, "outline_ft")}]}


def _structure(defs: dict[str, Any]) -> None:
    """What the models check in code, said in the schema: one position (lat/lon or
    north/east), shapes or outlines, the waypoint types."""
    for name in ("RawStart", "RawWaypoint", "RawMove"):
        defs[name].update(POSITION)
    defs["RawBuilding"].update(_shape("length_ft", "width_ft"))
    for name in ("RawNoFlyZone", "RawArea"):
        defs[name].update(_shape("radius_ft"))
    defs["RawWaypoint"]["properties"]["type"] = {
        "type": "integer", "enum": [int(t) for t in WaypointType],
        "description": "thesis §4.3.1: " + ", ".join(
            f"{int(t)} {t.name.lower().replace('_', ' ')}" for t in WaypointType)}


def mission_schema() -> dict[str, Any]:
    """The JSON Schema of a mission file."""
    schema = RawMission.model_json_schema()
    params = TypeAdapter(pm.Params).json_schema()
    defs: dict[str, Any] = {**schema.pop("$defs", {}), **params.pop("$defs", {})}
    params["description"] = ("planner parameters: any subset of the defaults, merged over the "
                             "vehicle's parameter set")
    defs["Params"] = params
    _describe(defs)
    _describe_mission(defs, schema)
    _structure(defs)
    ref = {"$ref": "#/$defs/Params"}
    schema["properties"]["planner"] = {**ref, "default": {}}
    event = defs.get("RawEvent", {}).get("properties", {})
    if "set_parameters" in event:
        event["set_parameters"] = {"anyOf": [ref, {"type": "null"}], "default": None,
                                   "description": "new planner parameters from this event on"}
    return {"$schema": DIALECT, **schema, "title": "ctgplan mission", "$defs": defs}
