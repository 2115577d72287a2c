"""Mission files: schema, validation, geodesy and the resolved, frozen Mission.

The names below are imported on first use (PEP 562), so importing
``ctgplan.missions.errors`` or ``.names`` does not load pyproj and pydantic.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {"CtgplanError": "errors", "MissionError": "errors", "Problem": "errors",
          "LocalFrame": "geodesy", "load_mission": "loader", "parse_mission": "loader",
          "CtgParams": "params", "CtgProfile": "params", "Params": "params",
          **{n: "model" for n in ("AltRef", "Building", "Event", "LandingMode", "Mission",
                                  "NoFlyZone", "Start", "TakeoffMode", "TerrainSource",
                                  "Waypoint", "WaypointType")}}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
