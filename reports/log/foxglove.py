"""Foxglove messages (protobuf) for what a viewer draws: fix, frames, scene, plan, log lines.

Foxglove's schemas are SI and ENU: positions in metres with x = east,
y = north, z = up (here: altitude MSL). ctgplan's local frame is north/east
feet; the conversion happens only here.
"""

from __future__ import annotations

import math

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ...missions.geodesy import FT_PER_M
from ...missions.model import Mission

FRAME, VEHICLE_FRAME = "enu", "vehicle"
LEVELS = {"info": Log.Level.INFO, "warning": Log.Level.WARNING, "error": Log.Level.ERROR}


def stamp(t_s: float) -> Timestamp:
    sec = int(math.floor(t_s))
    return Timestamp(seconds=sec, nanos=int(round((t_s - sec) * 1e9)) % 1_000_000_000)


def _m(ft: float) -> float:
    return float(ft) / FT_PER_M


def enu_pose(north_ft: float, east_ft: float, up_ft: float, yaw_rad: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=_m(east_ft), y=_m(north_ft), z=_m(up_ft)),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2), w=math.cos(yaw_rad / 2)))


def location_fixes(mission: Mission, t_s: np.ndarray, states: np.ndarray) -> list[LocationFix]:
    lat, lon = mission.frame.to_geodetic(states[:, 0], states[:, 1])
    return [LocationFix(timestamp=stamp(float(t)), frame_id=VEHICLE_FRAME, latitude=float(la),
                        longitude=float(lo), altitude=_m(s[2]))
            for t, la, lo, s in zip(t_s, np.atleast_1d(lat), np.atleast_1d(lon), states)]


def transforms(t_s: np.ndarray, states: np.ndarray) -> list[FrameTransform]:
    out = []
    for t, s in zip(t_s, states):
        yaw = math.atan2(s[3], s[4]) if math.hypot(s[3], s[4]) > 1.0 else 0.0   # ENU heading
        p = enu_pose(s[0], s[1], s[2], yaw)
        out.append(FrameTransform(timestamp=stamp(float(t)), parent_frame_id=FRAME,
                                  child_frame_id=VEHICLE_FRAME, translation=p.position,
                                  rotation=p.orientation))
    return out


def scene(mission: Mission, ground_ft, t_s: float) -> SceneUpdate:
    """Buildings (cubes on their ground), no-fly zones (tall cylinders), waypoints (spheres)."""
    ts = stamp(t_s)
    entities = []
    for b, base in zip(mission.buildings, ground_ft["buildings"]):
        yaw = math.radians(90.0 - b.heading_deg)        # heading from north -> ENU angle from east
        cube = CubePrimitive(pose=enu_pose(b.north_ft, b.east_ft, base + b.height_ft / 2, yaw),
                             size=Vector3(x=_m(b.length_ft), y=_m(b.width_ft), z=_m(b.height_ft)),
                             color=Color(r=0.55, g=0.55, b=0.6, a=0.9))
        entities.append(SceneEntity(timestamp=ts, frame_id=FRAME, id=f"building/{b.name}",
                                    cubes=[cube]))
    for z, base in zip(mission.no_fly_zones, ground_ft["zones"]):
        height = 3000.0
        cyl = CylinderPrimitive(pose=enu_pose(z.north_ft, z.east_ft, base + height / 2),
                                size=Vector3(x=_m(2 * z.radius_ft), y=_m(2 * z.radius_ft),
                                             z=_m(height)),
                                bottom_scale=1.0, top_scale=1.0, color=Color(r=0.9, g=0.2, b=0.2, a=0.3))
        entities.append(SceneEntity(timestamp=ts, frame_id=FRAME, id=f"zone/{z.name}",
                                    cylinders=[cyl]))
    for w, pos in zip(mission.waypoints, ground_ft["waypoints"]):
        sph = SpherePrimitive(pose=enu_pose(*pos), size=Vector3(x=6.0, y=6.0, z=6.0),
                              color=Color(r=0.1, g=0.5, b=1.0, a=1.0))
        entities.append(SceneEntity(timestamp=ts, frame_id=FRAME, id=f"waypoint/{w.name}",
                                    spheres=[sph]))
    return SceneUpdate(entities=entities)


def plan_poses(t_s: float, states: np.ndarray) -> PosesInFrame:
    return PosesInFrame(timestamp=stamp(t_s), frame_id=FRAME,
                        poses=[enu_pose(s[0], s[1], s[2]) for s in states])


def log_line(t_s: float, level: str, message: str) -> Log:
    return Log(timestamp=stamp(t_s), level=LEVELS[level], message=message, name="ctgplan")
