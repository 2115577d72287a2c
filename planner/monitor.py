"""Safety monitor: clearances of truth samples to buildings, no-fly zones and terrain.

Clearance to a building is the distance to its prism (horizontal beside it,
straight up or slanted above its top); to a no-fly zone the horizontal
distance to its circle (the zone bars the whole column of air); to terrain
the height above the ground. A sample inside a building or a zone, or more
than ``ground_contact_ft`` below the ground, is an incursion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from ..terrain.obstacles import Environment


@dataclass(frozen=True)
class Clearances:
    """Per sample: the nearest building, zone and the terrain (inf when there is none)."""

    building_ft: NDArray
    building: tuple[str, ...]
    zone_ft: NDArray
    zone: tuple[str, ...]
    terrain_ft: NDArray


@dataclass(frozen=True)
class Incursion:
    at_s: float
    kind: str              # building | no_fly_zone | terrain
    obstacle: str
    clearance_ft: float    # how deep (negative for terrain: below the ground)
    position_ft: tuple[float, float, float]


def clearances(env: Environment, points: NDArray) -> Clearances:
    p = np.atleast_2d(np.asarray(points, float))[:, :3]
    pts = shapely.points(p[:, :2])
    nb = len(env.buildings)
    best_b, name_b = np.full(len(p), np.inf), [""] * len(p)
    best_z, name_z = np.full(len(p), np.inf), [""] * len(p)
    for k, (fp, top, name) in enumerate(zip(env.footprints, env.tops_ft, env.names)):
        h = shapely.distance(fp, pts)
        if k < nb:
            d = np.where(p[:, 2] <= top, h, np.hypot(h, p[:, 2] - top))
            better = d < best_b
            best_b = np.where(better, d, best_b)
            name_b = [name if b else o for b, o in zip(better, name_b)]
        else:
            better = h < best_z
            best_z = np.where(better, h, best_z)
            name_z = [name if b else o for b, o in zip(better, name_z)]
    ground = env.ground_ft(p)
    terrain = np.where(np.isnan(ground), -np.inf, p[:, 2] - ground)
    return Clearances(best_b, tuple(name_b), best_z, tuple(name_z), terrain)


def incursions(c: Clearances, times_s: NDArray, points: NDArray, ground_contact_ft: float
               ) -> list[Incursion]:
    out = []
    for i, t in enumerate(times_s):
        pos = (float(points[i][0]), float(points[i][1]), float(points[i][2]))
        if c.building_ft[i] <= 0.0:
            out.append(Incursion(float(t), "building", c.building[i], 0.0, pos))
        if c.zone_ft[i] <= 0.0:
            out.append(Incursion(float(t), "no_fly_zone", c.zone[i], 0.0, pos))
        if c.terrain_ft[i] < -ground_contact_ft:
            out.append(Incursion(float(t), "terrain", "ground", float(c.terrain_ft[i]), pos))
    return out
