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
    """Per sample the nearest building (3-D to its prism) and zone (horizontal).

    Exact, through the environment's STRtrees: the horizontally nearest
    obstacle of each group bounds the answer, and only obstacles within that
    bound are measured, so a city of hundreds of footprints costs what a
    sample's neighbourhood costs.
    """
    p = np.atleast_2d(np.asarray(points, float))[:, :3]
    best_b, who_b = _nearest(env, p, *env.group_tree(zones=False))
    best_z, who_z = _nearest(env, p, *env.group_tree(zones=True))
    names = lambda who: tuple(env.names[k] if k >= 0 else "" for k in who)  # noqa: E731
    ground = env.ground_ft(p)
    terrain = np.where(np.isnan(ground), -np.inf, p[:, 2] - ground)
    return Clearances(best_b, names(who_b), best_z, names(who_z), terrain)


def _nearest(env: Environment, p: NDArray, group: NDArray, tree: shapely.STRtree
             ) -> tuple[NDArray, NDArray]:
    """(distance, obstacle index or -1) of the nearest obstacle of ``group`` (``tree`` holds
    their footprints) to each sample; ties go to the lower index. Buildings are measured to
    their prism, zones horizontally."""
    best, who = np.full(len(p), np.inf), np.full(len(p), -1)
    if not len(group) or not len(p):
        return best, who
    prints = tree.geometries
    pts = shapely.points(p[:, :2])
    pi, k = tree.query_nearest(pts, all_matches=False)
    bound = _distance(env, p, pi, group[k], shapely.distance(prints[k], pts[pi]))
    pi, k = tree.query(pts, predicate="dwithin", distance=bound * (1 + 1e-9) + 1e-6)
    d = _distance(env, p, pi, group[k], shapely.distance(prints[k], pts[pi]))
    order = np.lexsort((k, d, pi))                  # per sample: nearest, then lowest index
    ps = pi[order]
    first = np.r_[True, ps[1:] != ps[:-1]]
    best[ps[first]], who[ps[first]] = d[order][first], group[k[order][first]]
    return best, who


def _distance(env: Environment, p: NDArray, pi: NDArray, oi: NDArray, h: NDArray) -> NDArray:
    """Sample pi to obstacle oi: 3-D to a building's prism, horizontal to a zone."""
    top, z = env.tops_ft[oi], p[pi, 2]
    return np.where(np.isfinite(top) & (z > top), np.hypot(h, z - top), h)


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
