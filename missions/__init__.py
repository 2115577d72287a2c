"""Mission files: schema, validation, geodesy and the resolved, frozen Mission."""

from .errors import CtgplanError, MissionError, Problem
from .geodesy import LocalFrame
from .loader import load_mission, parse_mission
from .model import (
                    AltRef,
                    Building,
                    Event,
                    LandingMode,
                    Mission,
                    NoFlyZone,
                    Start,
                    TakeoffMode,
                    TerrainSource,
                    Waypoint,
                    WaypointType,
)
from .params import CtgParams, CtgProfile, Params

__all__ = ["AltRef", "Building", "CtgParams", "CtgProfile", "CtgplanError", "Event",
           "LandingMode", "LocalFrame", "Mission", "MissionError", "NoFlyZone", "Params",
           "Problem", "Start", "TakeoffMode", "TerrainSource", "Waypoint", "WaypointType",
           "load_mission", "parse_mission"]
