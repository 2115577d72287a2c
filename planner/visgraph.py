"""Visibility graphs: the corners a shortest path around polygons can bend at, and the
straight ways between points that cross no obstacle.

One construction for the two users: the lower bound of a leg (``lower_bound.shortest_path_ft``,
corners of the obstacles' outer rings) and the visibility planner (``visibility.build_route``,
with the corners that jut into an operating area's free inside as well).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import csr_array


def _turns(ring_pts: NDArray) -> NDArray:
    """The cross product at each vertex of a closed ring's points (no repeated last point)."""
    prev, nxt = np.roll(ring_pts, 1, axis=0), np.roll(ring_pts, -1, axis=0)
    u, v = ring_pts - prev, nxt - ring_pts
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def convex_corners(poly: shapely.Polygon) -> NDArray:
    """The vertices of the exterior ring where it turns outward (counter-clockwise ring)."""
    ring = np.asarray(shapely.orient_polygons(poly).exterior.coords)[:-1]
    return ring[_turns(ring) > 0]


def hole_corners(ring: shapely.LinearRing) -> NDArray:
    """The vertices of a hole's ring where the obstacle around it juts into the hole (the
    ring's reflex vertices, taken counter-clockwise)."""
    pts = np.asarray(shapely.orient_polygons(shapely.Polygon(ring)).exterior.coords)[:-1]
    return pts[_turns(pts) < 0].reshape(-1, 2)


def visibility_edges(nodes: NDArray, cores: Sequence[shapely.Geometry]) -> csr_array:
    """The symmetric graph of ``nodes`` (n x 2) joined where the straight way between two of
    them crosses none of ``cores``, weighted by its length (the obstacles shrunk a little,
    so that a way along a wall or through a corner counts as free)."""
    n = len(nodes)
    i, j = np.triu_indices(n, 1)
    segs = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    hit = np.zeros(len(segs), bool)
    if len(cores):
        # the tree over the segments, queried by the few obstacles: each is prepared once
        hit[shapely.STRtree(segs).query(list(cores), predicate="intersects")[1]] = True
    free = ~hit
    w = np.maximum(np.linalg.norm(nodes[i] - nodes[j], axis=1), 1e-9)[free]
    return csr_array((np.r_[w, w], (np.r_[i[free], j[free]], np.r_[j[free], i[free]])), shape=(n, n))
