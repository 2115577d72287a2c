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
    _structure(defs)
    ref = {"$ref": "#/$defs/Params"}
    schema["properties"]["planner"] = {**ref, "default": {}}
    event = defs.get("RawEvent", {}).get("properties", {})
    if "set_parameters" in event:
        event["set_parameters"] = {"anyOf": [ref, {"type": "null"}], "default": None,
                                   "description": "new planner parameters from this event on"}
    return {"$schema": DIALECT, **schema, "title": "ctgplan mission", "$defs": defs}
