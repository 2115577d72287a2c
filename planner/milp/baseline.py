"""Baseline only: the classic obstacle-avoidance MILP of thesis eqs. 1.41-1.47.

Each obstacle is a box in its own frame (a rotated building: along, across
and up) or a C-sided prism (a no-fly zone's polygon); at every step one binary
per face says "the vehicle is beyond this face", and at least one must hold
(eq. 1.47). This is what the thesis's CTG decoupling removes from the online
problem: its binaries grow with obstacles x faces x steps. It is here to be
measured against, not flown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from ...missions.model import Building, NoFlyZone, Outline
from ...missions.outlines import outline_geometry
from .blocks import BigM, add_indicator_rows
from .formulation import Formulation, Settings, VehicleVars
from .lp import INF, ModelBuilder
from .single_goal import SingleGoal, build_single_goal


@dataclass(frozen=True)
class Face:
    """Half-space ``normal . (x, y, z) >= offset`` (the outside of one face)."""

    normal: NDArray     # (3,)
    offset: float


def hull_faces(outline: Outline) -> list[Face]:
    """The vertical faces of the convex hull of a polygon outline (conservative: the
    obstacle MILP of eqs. 1.41-1.45 needs convex obstacles; holes and notches are filled)."""
    return polygon_faces(outline_geometry(outline))


def polygon_faces(poly: shapely.Geometry) -> list[Face]:
    """The vertical faces of the convex hull of a footprint (the whole column)."""
    hull = shapely.convex_hull(poly)
    c = np.asarray(shapely.orient_polygons(hull).exterior.coords)      # counter-clockwise
    faces = []
    for (n0, e0), (n1, e1) in zip(c[:-1], c[1:]):
        d = np.array([e1 - e0, -(n1 - n0), 0.0])        # outward normal of a ccw (n, e) ring
        d /= np.linalg.norm(d)
        faces.append(Face(d, float(d[0] * n0 + d[1] * e0)))
    return faces


def building_faces(b: Building, base_ft: float = 0.0) -> list[Face]:
    """The faces of a rotated building (eqs. 1.41-1.45 in the building's frame); a polygon
    building's are those of its convex hull."""
    if b.outline is not None:
        return [*hull_faces(b.outline), Face(np.array([0.0, 0.0, 1.0]), base_ft + b.height_ft)]
    hd = np.radians(b.heading_deg)
    along = np.array([np.cos(hd), np.sin(hd), 0.0])
    across = np.array([-np.sin(hd), np.cos(hd), 0.0])
    c = np.array([b.north_ft, b.east_ft, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    faces = []
    for d, half in ((along, b.length_ft / 2), (across, b.width_ft / 2)):
        faces.append(Face(d, float(d @ c + half)))
        faces.append(Face(-d, float(-d @ c + half)))
    faces.append(Face(up, base_ft + b.height_ft))      # above the roof (no face below ground)
    return faces


def zone_faces(z: NoFlyZone, sides: int = 8) -> list[Face]:
    """A no-fly zone as the polygon circumscribing its circle (no top: the whole column);
    a polygon zone as its convex hull."""
    if z.outline is not None:
        return hull_faces(z.outline)
    th = 2 * np.pi * np.arange(sides) / sides
    r = z.radius_ft / np.cos(np.pi / sides)
    c = np.array([z.north_ft, z.east_ft, 0.0])
    return [Face(np.array([np.cos(t), np.sin(t), 0.0]),
                 float(np.array([np.cos(t), np.sin(t), 0.0]) @ c + r * np.cos(np.pi / sides)))
            for t in th]


def add_obstacle_avoidance(mb: ModelBuilder, v: VehicleVars, obstacles: list[list[Face]],
                           big_m: BigM, s: Settings) -> None:
    """Eqs. (1.41)-(1.47) for every obstacle, face and step 1..H."""
    pos = v.state[1:, :3]
    steps = pos.shape[0]
    for o, faces in enumerate(obstacles):
        b = mb.binary(f"bobs{o}", (steps, len(faces)))
        for f, face in enumerate(faces):
            # -n.p <= -offset + M (1 - b): beyond face f when b = 1             eqs. 1.41-1.46
            add_indicator_rows(mb, f"obs{o}-face{f}", pos, np.broadcast_to(-face.normal, pos.shape),
                               -face.offset, big_m, on=(b[:, f],), eq="1.41-1.46")
        mb.rows(f"obs{o}-any", b, 1.0, 1.0, INF, eq="1.47")                      # eq. (1.47)


def build_baseline(p: SingleGoal, obstacles: list[list[Face]], s: Settings = Settings()) -> Formulation:
    return build_single_goal(
        p, s, extra=lambda mb, v, big_m, st: add_obstacle_avoidance(mb, v, obstacles, big_m, st),
        name="obstacle_baseline")
