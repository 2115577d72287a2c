"""Foxglove messages (protobuf) for what a viewer draws: fix, frames, scene, plan, log lines.

Foxglove's schemas are SI and ENU: positions in metres with x = east,
y = north, z = up (here: altitude MSL). ctgplan's local frame is north/east
feet; the conversion happens only here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ...missions.geodesy import FT_PER_M
from ...missions.model import Mission
from ...missions.outlines import outline_geometry

FRAME, VEHICLE_FRAME = "enu", "vehicle"
MAX_LABELS = 40          # obstacles labelled in the 3-D scene (waypoints always are)
LEVELS = {"info": Log.Level.INFO, "warning": Log.Level.WARNING, "error": Log.Level.ERROR}


def stamp(t_s: float) -> Timestamp:
    sec = int(math.floor(t_s))
    return Timestamp(seconds=sec, nanos=int(round((t_s - sec) * 1e9)) % 1_000_000_000)


def shift_stamps(message: Any, ns: int) -> Any:
    """``message`` with every Timestamp in it (nested and repeated too) moved on by ``ns``."""
    if not ns:
        return message
    for field, value in message.ListFields():
        if field.message_type is None:
            continue
        items = value if field.is_repeated else [value]
        for item in items:
            if isinstance(item, Timestamp):
                total = item.seconds * 1_000_000_000 + item.nanos + ns
                item.seconds, item.nanos = divmod(total, 1_000_000_000)
            elif hasattr(item, "ListFields"):
                shift_stamps(item, ns)
    return message


def to_m(ft: float) -> float:
    """Feet to the metres of Foxglove's schemas."""
    return float(ft) / FT_PER_M


def enu_pose(north_ft: float, east_ft: float, up_ft: float, yaw_rad: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=to_m(east_ft), y=to_m(north_ft), z=to_m(up_ft)),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2), w=math.cos(yaw_rad / 2)))


def location_fixes(mission: Mission, t_s: np.ndarray, states: np.ndarray) -> list[LocationFix]:
    """One fix per sample, with its ENU velocity (m/s) and, when moving, its heading
    (radians clockwise from north)."""
    lat, lon = mission.frame.to_geodetic(states[:, 0], states[:, 1])
    out = []
    for t, la, lo, s in zip(t_s, np.atleast_1d(lat), np.atleast_1d(lon), states):
        fix = LocationFix(timestamp=stamp(float(t)), frame_id=VEHICLE_FRAME, latitude=float(la),
                          longitude=float(lo), altitude=to_m(s[2]),
                          velocity=Vector3(x=to_m(s[4]), y=to_m(s[3]), z=to_m(s[5])))
        if math.hypot(s[3], s[4]) > 1.0:
            fix.heading = math.atan2(s[4], s[3])
        out.append(fix)
    return out


def label(text: str, north_ft: float, east_ft: float, up_ft: float) -> TextPrimitive:
    return TextPrimitive(pose=enu_pose(north_ft, east_ft, up_ft), billboard=True, font_size=14.0,
                         scale_invariant=True, color=Color(r=1.0, g=1.0, b=1.0, a=1.0), text=text)


def transforms(t_s: np.ndarray, states: np.ndarray) -> list[FrameTransform]:
    out = []
    for t, s in zip(t_s, states):
        yaw = math.atan2(s[3], s[4]) if math.hypot(s[3], s[4]) > 1.0 else 0.0   # ENU heading
        p = enu_pose(s[0], s[1], s[2], yaw)
        out.append(FrameTransform(timestamp=stamp(float(t)), parent_frame_id=FRAME,
                                  child_frame_id=VEHICLE_FRAME, translation=p.position,
                                  rotation=p.orientation))
    return out


def scene(mission: Mission, ground_ft, t_s: float, unseen: frozenset[str] = frozenset(),
          prisms: dict[tuple, TriangleListPrimitive] | None = None) -> SceneUpdate:
    """Buildings (cubes or extruded polygons on their ground), no-fly zones (tall cylinders
    or prisms), waypoints (spheres); each labelled with its name (obstacles only up to
    :data:`MAX_LABELS`). Buildings a sensor has not seen yet (``unseen``) are pale and
    see-through, labelled so. ``prisms`` keeps the polygon buildings' triangles from one
    scene to the next (a sighting redraws the whole scene)."""
    prisms = {} if prisms is None else prisms
    ts = stamp(t_s)
    entities = []
    named = len(mission.buildings) + len(mission.no_fly_zones) <= MAX_LABELS
    solid, red = Color(r=0.55, g=0.55, b=0.6, a=0.9), Color(r=0.9, g=0.2, b=0.2, a=0.3)
    ghost = Color(r=0.8, g=0.85, b=0.95, a=0.2)
    for b, base in zip(mission.buildings, ground_ft["buildings"]):
        grey = ghost if b.name in unseen else solid
        ent = SceneEntity(timestamp=ts, frame_id=FRAME, id=f"building/{b.name}")
        if b.outline is not None:
            key = (b.name, b.outline, base, b.height_ft, b.name in unseen)
            if key not in prisms:
                prisms[key] = prism(outline_geometry(b.outline), base, base + b.height_ft, grey)
            ent.triangles.append(prisms[key])
        else:
            yaw = math.radians(90.0 - b.heading_deg)    # heading from north -> ENU angle from east
            ent.cubes.append(CubePrimitive(
                pose=enu_pose(b.north_ft, b.east_ft, base + b.height_ft / 2, yaw),
                size=Vector3(x=to_m(b.length_ft), y=to_m(b.width_ft), z=to_m(b.height_ft)), color=grey))
        if named:
            ent.texts.append(label(b.name + (" (unseen)" if b.name in unseen else ""),
                                   b.north_ft, b.east_ft, base + b.height_ft + 15.0))
        entities.append(ent)
    for z, base in zip(mission.no_fly_zones, ground_ft["zones"]):
        height = 3000.0
        ent = SceneEntity(timestamp=ts, frame_id=FRAME, id=f"zone/{z.name}")
        if z.outline is not None:
            ent.triangles.append(prism(outline_geometry(z.outline), base, base + height, red))
        else:
            ent.cylinders.append(CylinderPrimitive(
                pose=enu_pose(z.north_ft, z.east_ft, base + height / 2),
                size=Vector3(x=to_m(2 * z.radius_ft), y=to_m(2 * z.radius_ft), z=to_m(height)),
                bottom_scale=1.0, top_scale=1.0, color=red))
        if named:
            ent.texts.append(label(z.name, z.north_ft, z.east_ft, base + 300.0))
        entities.append(ent)
    for w, pos in zip(mission.waypoints, ground_ft["waypoints"]):
        sph = SpherePrimitive(pose=enu_pose(*pos), size=Vector3(x=6.0, y=6.0, z=6.0),
                              color=Color(r=0.1, g=0.5, b=1.0, a=1.0))
        entities.append(SceneEntity(timestamp=ts, frame_id=FRAME, id=f"waypoint/{w.name}",
                                    spheres=[sph], texts=[label(w.name, pos[0], pos[1], pos[2] + 30.0)]))
    return SceneUpdate(entities=entities)


def deletion(t_s: float, entity_id: str) -> SceneEntityDeletion:
    """Delete the scene entity ``entity_id`` (an obstacle removed, a waypoint deleted)."""
    return SceneEntityDeletion(timestamp=stamp(t_s), type=SceneEntityDeletion.Type.MATCHING_ID,
                               id=entity_id)


def prism(geom, base_ft: float, top_ft: float, color: Color) -> TriangleListPrimitive:
    """An extruded footprint (x = north, y = east) as triangles: the roof, triangulated
    with its holes (constrained Delaunay), and two triangles per wall edge."""
    pts: list[Point3] = []

    def p(n: float, e: float, z: float) -> Point3:
        return Point3(x=to_m(e), y=to_m(n), z=to_m(z))

    polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
    for poly in polys:
        for tri in shapely.constrained_delaunay_triangles(poly).geoms:
            pts += [p(n, e, top_ft) for n, e in list(tri.exterior.coords)[:3]]
        for ring in (poly.exterior, *poly.interiors):
            c = np.asarray(ring.coords)
            for (n0, e0), (n1, e1) in zip(c[:-1], c[1:]):
                pts += [p(n0, e0, base_ft), p(n1, e1, base_ft), p(n1, e1, top_ft),
                        p(n0, e0, base_ft), p(n1, e1, top_ft), p(n0, e0, top_ft)]
    return TriangleListPrimitive(pose=enu_pose(0.0, 0.0, 0.0), points=pts, color=color)


def plan_poses(t_s: float, states: np.ndarray) -> PosesInFrame:
    return PosesInFrame(timestamp=stamp(t_s), frame_id=FRAME,
                        poses=[enu_pose(s[0], s[1], s[2]) for s in states])


def log_line(t_s: float, level: str, message: str) -> Log:
    return Log(timestamp=stamp(t_s), level=LEVELS[level], message=message, name="ctgplan")
