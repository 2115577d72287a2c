"""The log's topics: ctgplan's own (JSON, feet and seconds) and Foxglove's (protobuf, SI).

ctgplan topics (JSON messages, one JSON schema each, log time = simulated time):

    /ctgplan/state       truth samples of each step: t_s, states (n, 9), command, wind,
                         phase, clearances to buildings, zones and terrain
    /ctgplan/step        each planning step: task, predicted state, local waypoint, speed
                         bound, plan over the horizon, solves (status, objective, sizes),
                         command, fallback
    /ctgplan/timing      wall-clock measurements only (solve and map times): the one
                         topic that differs between two runs of the same mission and seed
    /ctgplan/event       scripted events applied, with the CTG maps they dropped
    /ctgplan/transition  arrivals, phases and landing stages, touchdown
    /ctgplan/leg         each leg as it begins: the lower bound of its flight time and its
                         parts (shortest way, horizontal, vertical, take-off)
    /ctgplan/map         CTG maps computed (waypoint, reason, size)
    /ctgplan/incursion   safety-monitor incursions with their clearance
    /ctgplan/outcome     how the run ended (the last message of a finished log)

Foxglove topics, for a viewer: ``/vehicle/fix`` (LocationFix), ``/tf``
(FrameTransform enu -> vehicle), ``/scene`` (SceneUpdate: buildings as cubes,
no-fly zones as cylinders, waypoints as spheres), ``/plan`` (PosesInFrame) and
``/log`` (Log). Foxglove frames are ENU in metres: x = east, y = north.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np

STATE, STEP, TIMING = "/ctgplan/state", "/ctgplan/step", "/ctgplan/timing"
EVENT, TRANSITION, MAP = "/ctgplan/event", "/ctgplan/transition", "/ctgplan/map"
INCURSION, OUTCOME = "/ctgplan/incursion", "/ctgplan/outcome"
LEG = "/ctgplan/leg"
JSON_TOPICS = (STATE, STEP, TIMING, EVENT, TRANSITION, LEG, MAP, INCURSION, OUTCOME)
DETERMINISTIC_TOPICS = (STATE, STEP, EVENT, TRANSITION, LEG, MAP, INCURSION, OUTCOME)
FIX, TF, SCENE, PLAN, LOG = "/vehicle/fix", "/tf", "/scene", "/plan", "/log"

PROFILE = "ctgplan"
METADATA_NAME = "ctgplan"
RUN_METADATA = "run"          # started_utc, host: differs between runs, so not on a topic
MISSION_ATTACHMENT, PARAMS_ATTACHMENT = "mission.yaml", "params.json"
OBSTACLES_ATTACHMENT = "obstacles/{index}.geojson"     # the mission's obstacle_files[index]
TERRAIN_ATTACHMENT_PREFIX = "terrain/"


def schema_of(topic: str) -> dict[str, Any]:
    """A permissive JSON schema naming the topic's record (documentation for viewers)."""
    return {"title": topic.rsplit("/", 1)[-1], "type": "object",
            "description": f"ctgplan {topic} record (feet, seconds; see reports/log/topics.py)"}


def jsonable(obj: Any) -> Any:
    """Dataclasses, numpy arrays and scalars as plain JSON values (NaN/inf as null/strings)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def split_wall(data: Any) -> tuple[Any, dict[str, Any]]:
    """``data`` without its ``wall_*`` fields, and those fields (flattened with their path)."""
    wall: dict[str, Any] = {}

    def strip(v: Any, path: str) -> Any:
        if isinstance(v, dict):
            out = {}
            for k, x in v.items():
                if k.startswith("wall_"):
                    wall[f"{path}{k}"] = x
                else:
                    out[k] = strip(x, f"{path}{k}.")
            return out
        if isinstance(v, list):
            return [strip(x, f"{path}{i}.") for i, x in enumerate(v)]
        return v

    return strip(data, ""), wall


def encode(data: Any) -> bytes:
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode()


def decode(raw: bytes) -> Any:
    return json.loads(raw)


def ns(t_s: float) -> int:
    return int(round(t_s * 1e9))
