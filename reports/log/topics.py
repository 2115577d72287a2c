"""The log's topics: ctgplan's own (JSON, feet and seconds) and Foxglove's (protobuf, SI).

ctgplan topics (JSON messages, log time = simulated time; each channel carries
the JSON Schema of :mod:`.schemas`, each message is built by :mod:`.messages`):

    /ctgplan/state       truth samples of each step: t_s and the nine state columns
                         (north_ft ... a_up_fps2), horizontal speed, command, wind,
                         phase, clearances to buildings, zones and terrain (AGL)
    /ctgplan/truth       one message per truth sample (10 Hz), scalar fields for plots:
                         position, AGL, speeds and accelerations in ft and in m, lat/lon
    /ctgplan/step        each planning step: task, predicted state, local waypoint, speed
                         bound, plan over the horizon (columns), solves (status and its
                         code, objective, sizes), command, fallback; flat for plotting:
                         status, objective, flown speeds, AGL, distances to the waypoints
    /ctgplan/timing      wall-clock measurements only (build, solve, per formulation, map and
                         run times): the one topic that differs between two runs of the same
                         mission and seed
    /ctgplan/event       scripted events applied, with the CTG maps they dropped
    /ctgplan/transition  arrivals, phases and landing stages, touchdown
    /ctgplan/leg         each leg as it begins: the lower bound of its flight time and its
                         parts (shortest way, horizontal, vertical, take-off)
    /ctgplan/map         CTG maps computed (waypoint, reason, size)
    /ctgplan/incursion   safety-monitor incursions with their clearance
    /ctgplan/outcome     how the run ended (the last message of a finished log)

Foxglove topics, for a viewer (protobuf, schemas of foxglove-schemas-protobuf):
``/vehicle/fix`` (LocationFix with velocity and heading), ``/tf`` (FrameTransform
enu -> vehicle), ``/scene`` (SceneUpdate: buildings as cubes or extruded polygons,
no-fly zones as cylinders or prisms, waypoints as spheres, labels; deletions when
an obstacle is removed), ``/track`` (SceneUpdate: the flown track, one line per
step), ``/terrain`` (SceneUpdate: the ground as a triangle mesh), ``/ctg``
(Grid: each CTG map computed, one field per layer), ``/geojson`` (GeoJSON for
the Map panel), ``/plan`` (PosesInFrame) and ``/log`` (Log). Foxglove frames
are ENU in metres: x = east, y = north (:mod:`.scene`, :mod:`.foxglove`).
"""

from __future__ import annotations

import json
from typing import Any

STATE, STEP, TIMING = "/ctgplan/state", "/ctgplan/step", "/ctgplan/timing"
EVENT, TRANSITION, MAP = "/ctgplan/event", "/ctgplan/transition", "/ctgplan/map"
INCURSION, OUTCOME = "/ctgplan/incursion", "/ctgplan/outcome"
LEG, TRUTH = "/ctgplan/leg", "/ctgplan/truth"
JSON_TOPICS = (STATE, TRUTH, STEP, TIMING, EVENT, TRANSITION, LEG, MAP, INCURSION, OUTCOME)
DETERMINISTIC_TOPICS = (STATE, TRUTH, STEP, EVENT, TRANSITION, LEG, MAP, INCURSION, OUTCOME)
SKIPPED_ON_READ = (TRUTH,)    # /ctgplan/state again, per sample: for viewers, not read back
FIX, TF, SCENE, PLAN, LOG = "/vehicle/fix", "/tf", "/scene", "/plan", "/log"
TRACK, TERRAIN, CTG, GEOJSON = "/track", "/terrain", "/ctg", "/geojson"

PROFILE = "ctgplan"
METADATA_NAME = "ctgplan"
RUN_METADATA = "run"          # started_utc, host: differs between runs, so not on a topic
TIME_METADATA = "time"        # anchor_ns: the UTC instant (ns since 1970) of simulated t = 0
MISSION_ATTACHMENT, PARAMS_ATTACHMENT = "mission.yaml", "params.json"
SENSOR_ATTACHMENT = "sensor.json"     # the sensor as flown (also one set with --set sensor.*)
OBSTACLES_ATTACHMENT = "obstacles/{index}.geojson"     # the mission's obstacle_files[index]
TERRAIN_ATTACHMENT_PREFIX = "terrain/"


def encode(data: Any) -> bytes:
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode()


def decode(raw: bytes) -> Any:
    return json.loads(raw)


def ns(t_s: float) -> int:
    return int(round(t_s * 1e9))
