"""A convex region of free space around the sight line (``guidance.sight_corridor: region``).

Beyond the thesis. The local waypoint in sight (:func:`.local_goal.sight_local_goal`)
clears only its own straight segment; a plan that turns at speed swings wide of it,
and a plan that arrives fast may not stop before the wall past its goal. The
region keeps every planned position (steps 1..H, soft) where the vehicle keeps
the CTG clearance from every obstacle reaching the line's altitude: a polygon of
half-planes, one per obstacle that is not already outside the others', each
through the obstacle's point nearest the line, moved toward the line by the
clearance. This is the safe-flight-corridor construction of the quadrotor
literature (nearest obstacle first, separating half-planes) on one segment.

Non-convex footprints (polygon buildings, the outside of an operating area) are
taken as their triangles (``Environment.convex_parts``), so that every
half-plane separates exactly.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray

from ..terrain.obstacles import Environment
from .tasks import Corridor


def free_region(env: Environment, a_ft: NDArray, b_ft: NDArray, reach_ft: float,
                clearance_ft: float) -> Corridor | None:
    """The half-planes around the segment ``a_ft`` -> ``b_ft`` (3-D, ft) that keep the
    CTG clearance from every obstacle within ``reach_ft`` of ``a_ft`` reaching the
    segment's lower end (less the clearance); None when no obstacle is that near.

    Each half-plane holds the whole segment (those of obstacles nearer than the
    clearance pass through the segment's nearest point instead), so the region is
    never empty; an obstacle the segment crosses is left out (the sight line is
    checked clear before, with the same clearance).
    """
    a, b = np.asarray(a_ft, float), np.asarray(b_ft, float)
    low = min(a[2], b[2]) - clearance_ft
    _, oi, _ = env.near_pairs(a[None], reach_ft + clearance_ft)
    oi = np.unique(oi[env.tops_ft[oi] >= low])
    if not len(oi):
        return None
    parts, owner = env.convex_parts()
    seg = shapely.LineString([a[:2], b[:2]]) if np.any(a[:2] != b[:2]) else shapely.Point(a[:2])
    arr = parts[np.isin(owner, oi)]
    dist = shapely.distance(seg, arr)
    keep = (dist > 1e-6) & (dist <= reach_ft + clearance_ft)   # crossed: a sight line is clear of it
    arr, dist = arr[keep], dist[keep]
    if not len(arr):
        return None
    corners, of = shapely.get_coordinates(arr, return_index=True)
    starts = np.flatnonzero(np.r_[True, of[1:] != of[:-1]])
    near = shapely.get_coordinates(shapely.shortest_line(seg, arr)).reshape(-1, 2, 2)
    out = np.zeros(len(arr), bool)        # beyond a half-plane by the clearance already
    normals: list[NDArray] = []
    offsets: list[float] = []
    for k in np.argsort(dist, kind="stable"):
        if out[k]:
            continue
        p_seg, p_obs = near[k]
        n = (p_obs - p_seg) / dist[k]
        off = float(max(n @ p_obs - clearance_ft, n @ p_seg))
        normals.append(n)
        offsets.append(off)
        out |= np.minimum.reduceat(corners @ n, starts) >= off + clearance_ft - 1e-6
    return Corridor(np.array(normals), np.array(offsets))
