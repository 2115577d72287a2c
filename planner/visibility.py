"""The thesis's second alternative (§1.1.3): a visibility graph instead of the CTG map.

The obstacles the vehicle cannot fly over (a top above the goal's altitude
less the CTG clearance) are grown by the CTG clearance (mitred, as the CTG
decomposition grows them); their convex corners and the goal are the graph's
nodes, joined where the straight segment stays clear of every grown
footprint, and one Dijkstra search from the goal gives every corner its
shortest way. :meth:`VisibilityRoute.path_to_goal` then answers what the CTG
map answers (the route from a point: the best visible corner, then its chain
to the goal), so the same local-waypoint rule and single-goal MILP fly it; the
route's remaining length at the reference speed is its cost-to-go. The graph
is horizontal: the route's altitude runs linearly from the point to the goal.
What the thesis says against it: paths through corners only, close to them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra

from ..missions.errors import CtgplanError
from ..terrain.obstacles import Environment
from .visgraph import convex_corners, hole_corners, visibility_edges

MAX_CORNERS = 1_500         # beyond this the graph (corners^2 segments) is refused
WINDOW_PAD_FT = 3_000.0     # obstacles this far beyond the box of start and goal are left out


@dataclass(frozen=True)
class VisibilityRoute:
    """Shortest horizontal ways to ``goal_ft`` through the corners of the grown obstacles."""

    env: Environment
    goal_ft: NDArray
    corners: NDArray                 # (K, 2) north, east
    to_goal_ft: NDArray              # (K,) shortest way from each corner (inf: none)
    next_node: NDArray               # (K,) next corner on it, K = the goal itself, -1 none
    cores: tuple = field(repr=False)     # grown footprints shrunk by 1e-3 ft (segment tests)

    @property
    def n_nodes(self) -> int:
        return len(self.corners)

    def _visible(self, p: NDArray, targets: NDArray) -> NDArray:
        if not len(targets):
            return np.zeros(0, bool)
        segs = shapely.linestrings(np.stack([np.repeat(p[None, :2], len(targets), 0), targets], 1))
        hit = np.zeros(len(segs), bool)
        if self.cores:
            hit[shapely.STRtree(segs).query(list(self.cores), predicate="intersects")[1]] = True
        return ~hit

    def path_to_goal(self, point) -> NDArray:
        """The route from ``point`` (n, 3): the point, the corners, the goal; one point
        (the point itself) when no route exists."""
        p = np.asarray(point, float)
        g = np.asarray(self.goal_ft, float)
        if self._visible(p, g[None, :2])[0]:
            chain: list[NDArray] = []
        else:
            see = self._visible(p, self.corners)
            total = np.where(see, np.linalg.norm(self.corners - p[:2], axis=1) + self.to_goal_ft, np.inf)
            if not np.isfinite(total).any():
                return p[None].copy()
            k, chain = int(np.argmin(total)), []
            while 0 <= k < len(self.corners):
                chain.append(self.corners[k])
                k = int(self.next_node[k])
            if k < 0:
                return p[None].copy()
        ne = np.vstack([p[None, :2], *[c[None] for c in chain], g[None, :2]])
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ne, axis=0), axis=1))])
        z = p[2] + (g[2] - p[2]) * (s / s[-1] if s[-1] > 0 else s)
        return np.column_stack([ne, z])

    def remaining_ft(self, point) -> float:
        path = self.path_to_goal(point)
        return float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum()) if len(path) > 1 \
            else float("inf")


def build_route(env: Environment, from_ft: NDArray, goal_ft: NDArray, clearance_ft: float) -> VisibilityRoute:
    """The visibility graph toward ``goal_ft`` around the obstacles near the leg."""
    a, g = np.asarray(from_ft, float), np.asarray(goal_ft, float)
    lo, hi = np.minimum(a[:2], g[:2]) - WINDOW_PAD_FT, np.maximum(a[:2], g[:2]) + WINDOW_PAD_FT
    box = shapely.box(lo[0], lo[1], hi[0], hi[1])
    tall = [fp for fp, top in zip(env.footprints, env.tops_ft)
            if top + clearance_ft > g[2] and fp.intersects(box)]
    grown = shapely.union_all([shapely.buffer(fp, clearance_ft, join_style="mitre") for fp in tall]) \
        if tall else shapely.Polygon()
    polys = [q for q in (grown.geoms if hasattr(grown, "geoms") else [grown])
             if isinstance(q, shapely.Polygon) and not q.is_empty]
    # courtyards are filled (no way in or out of them), but not a hole holding the leg's
    # ends: the free space inside an operating area (its outside is one obstacle with a hole)
    ends = shapely.points(np.vstack([a[:2], g[:2]]))
    shells = [shapely.Polygon(q.exterior, [h for h in q.interiors
                                           if shapely.Polygon(h).contains(ends).any()])
              for q in polys]
    if any(s.contains(shapely.Point(g[:2])) for s in shells):
        raise CtgplanError(f"the goal at north {g[0]:.0f} ft, east {g[1]:.0f} ft lies inside an "
                           "obstacle grown by the clearance: no visibility route")
    cores = tuple(s.buffer(-1e-3) for s in shells)
    corners = np.vstack([np.vstack([convex_corners(shapely.Polygon(s.exterior)),
                                    *(hole_corners(h) for h in s.interiors)]) for s in shells]) \
        if shells else np.zeros((0, 2))
    if len(corners):                      # corners inside another obstacle are no way through
        inside = np.zeros(len(corners), bool)
        inside[shapely.STRtree(shapely.points(corners)).query(list(cores), predicate="contains")[1]] = True
        corners = corners[~inside]
    if len(corners) > MAX_CORNERS:
        raise CtgplanError(f"{len(corners)} obstacle corners near the leg: more than the visibility "
                           f"planner's {MAX_CORNERS}")
    nodes = np.vstack([corners, g[None, :2]])
    n = len(nodes)
    graph = visibility_edges(nodes, cores)
    dist, pred = dijkstra(graph, indices=n - 1, return_predecessors=True)
    k = len(corners)
    nxt = np.where(pred[:k] == n - 1, k, pred[:k])
    nxt = np.where(np.isfinite(dist[:k]), nxt, -1)
    return VisibilityRoute(env, g.copy(), corners, dist[:k], nxt.astype(int), cores)
