"""The global cost-to-go map (thesis §2.3): shortest time from every node to the goal.

The thesis propagates costs from the goal with a label-correcting value
iteration; the result is the single-source shortest path from the goal on the
node graph with arcs stored head-first, which ``scipy.sparse.csgraph.dijkstra``
computes exactly (the choice against scikit-image's MCP and scikit-fmm is
measured in ``tests/bench`` and quoted in docs/benchmarks.md).

Between nodes the map answers with one more arc: the cost at a point is the
least (arc time to a visible node nearby + that node's cost), and the descent
direction points to that node.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from ..missions.errors import GoalBlockedError, GoalUnreachableError, TerrainCoverageError
from ..missions.params import CtgParams
from . import graph as graph_module
from .graph import arc_time_s, build_graph, implicit_search
from .lattice import Decomposition, decompose_on_ground, horizontal_window, layer_altitudes
from .obstacles import Environment, as_points

_NEIGHBOURS = 27


@dataclass(frozen=True)
class CtgMap:
    """A solved cost-to-go map toward ``goal_ft``.

    ``lattice_index`` (M, 3) [layer, i, j] of every node, ``xyz_ft`` (M, 3) their
    positions, ``cost_s`` (M,) time to the goal (inf when the node cannot reach it),
    ``next_node`` (M,) the next node on the way (M means the goal itself, -1
    unreachable), ``graph`` the (M+1, M+1) transposed arc-time matrix whose last
    row and column are the goal (empty arc slots are zero-time self-loops), ``n_arcs`` its number of real arcs.
    ``graph`` is None in a map kept for flight (:meth:`without_graph`) and in one of
    ``graph.IMPLICIT_MIN_NODES`` nodes or more (searched without the matrix, its
    ``n_arcs`` then the arcs of the nodes that reach the goal): the queries read
    the search's results only.
    """

    decomposition: Decomposition
    env: Environment
    params: CtgParams
    goal_ft: NDArray
    lattice_index: NDArray
    xyz_ft: NDArray
    speed_fps: NDArray
    cost_s: NDArray
    next_node: NDArray
    graph: sp.csr_array | None
    n_arcs: int
    query_radius_ft: float

    def without_graph(self) -> CtgMap:
        """The same map without its arc matrix (the largest part of it, which no query
        reads once the search is done): what a flight keeps in its cache."""
        return replace(self, graph=None)

    @cached_property
    def _tree(self) -> cKDTree:
        return cKDTree(self.xyz_ft)

    @property
    def n_nodes(self) -> int:
        return len(self.cost_s)

    def _candidates(self, points: NDArray) -> tuple[NDArray, NDArray]:
        """(N, K+1) candidate total costs and node indices (M = goal) for each point."""
        m = self.n_nodes
        k = min(_NEIGHBOURS, m)
        dist, idx = self._tree.query(points, k=k, distance_upper_bound=self.query_radius_ft)
        idx = np.asarray(idx).reshape(len(points), k)
        idx = np.concatenate([idx, np.full((len(points), 1), m)], axis=1)   # the goal too
        ok = idx < m
        ok[:, -1] = np.linalg.norm(points - self.goal_ft, axis=1) <= self.query_radius_ft
        total = np.full(idx.shape, np.inf)
        pi, ci = np.nonzero(ok)
        target = np.where(idx[pi, ci] < m, idx[pi, ci], 0)
        to_goal = idx[pi, ci] == m
        end = np.where(to_goal[:, None], self.goal_ft, self.xyz_ft[target])
        t = arc_time_s(points[pi], end, self.speed_fps[target], self.params.climb_speed_fps)
        t += np.where(to_goal, 0.0, self.cost_s[target])
        if len(pi):
            t[self.env.segment_blocked(points[pi], end)] = np.inf
        total[pi, ci] = t
        return total, idx

    def cost_at(self, points: ArrayLike) -> NDArray:
        """Time to the goal (s) from each point: exact at nodes, one arc more elsewhere.

        inf where no node within reach sees the point or none reaches the goal.
        """
        total, _ = self._candidates(as_points(points))
        return total.min(axis=1)

    def next_hop(self, points: ArrayLike) -> tuple[NDArray, NDArray]:
        """(N,) node index each point should fly to next (M = the goal, -1 none), and its cost."""
        p = as_points(points)
        total, idx = self._candidates(p)
        rows = np.arange(len(total))
        best = idx[rows, np.argmin(total, axis=1)]
        cost = total[rows, np.argmin(total, axis=1)]
        # a point sitting on a node flies on to that node's successor
        on_node = (best < self.n_nodes) & (
            np.linalg.norm(self.node_position(best) - p, axis=1) < 1e-6)
        best = np.where(on_node, self.next_node[np.minimum(best, self.n_nodes - 1)], best)
        return np.where(np.isfinite(cost), best, -1), cost

    def node_position(self, index: NDArray) -> NDArray:
        """Positions of node indices (M = the goal)."""
        index = np.asarray(index)
        pos = self.xyz_ft[np.clip(index, 0, self.n_nodes - 1)]
        return np.where((index == self.n_nodes)[..., None], self.goal_ft, pos)

    def descent_direction(self, points: ArrayLike) -> NDArray:
        """(N, 3) unit vectors along the steepest descent of the CTG (zeros when none)."""
        p = as_points(points)
        hop, _ = self.next_hop(p)
        d = self.node_position(np.maximum(hop, 0)) - p
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        ok = (hop >= 0)[:, None] & (norm > 1e-9)
        return np.where(ok, d / np.where(norm > 0, norm, 1.0), 0.0)

    def path_to_goal(self, point: ArrayLike) -> NDArray:
        """(K, 3) polyline from ``point`` through the next-node chain to the goal.

        Just the point when it cannot reach the goal.
        """
        p = as_points(point)[0]
        hop, _ = self.next_hop(p[None])
        path = [p]
        node = int(hop[0])
        for _ in range(self.n_nodes + 1):
            if node < 0:
                break
            path.append(self.node_position(np.array(node)))
            if node == self.n_nodes:
                break
            node = int(self.next_node[node])
        return np.array(path)

    def lattice_costs(self) -> NDArray:
        """(nl, ni, nj) cost on every lattice point: NaN where blocked.

        Free points that are not nodes (open space between coarse nodes, far
        from obstacles, so their arcs are clear) get one fine arc more: the least
        arc time at the fast speed to a node within ``refine - 1`` fine steps
        (and one layer) plus that node's cost, computed as a stencil on the grid,
        or the direct arc to the goal when it is within reach.
        """
        dec = self.decomposition
        w = dec.window
        out: NDArray = np.full(dec.active.shape, np.inf)
        out[tuple(self.lattice_index.T)] = self.cost_s
        gaps = dec.free & ~dec.active
        if gaps.any():
            r = w.refine - 1
            pad = np.pad(out, ((1, 1), (r, r), (r, r)), constant_values=np.inf)
            dz = float(np.diff(w.z_ft)[0]) if len(w.z_ft) > 1 else 0.0
            best = np.full(out.shape, np.inf)
            nl, ni, nj = out.shape
            for dl in (-1, 0, 1):
                for di in range(-r, r + 1):
                    for dj in range(-r, r + 1):
                        if (dl, di, dj) == (0, 0, 0):
                            continue
                        t = max(np.hypot(di, dj) * w.fine_ft / self.params.fast_speed_fps,
                                abs(dl) * dz / self.params.climb_speed_fps)
                        view = pad[1 + dl:1 + dl + nl, r + di:r + di + ni, r + dj:r + dj + nj]
                        np.minimum(best, view + t, out=best)
            idx = np.argwhere(gaps)
            pts = dec.positions(idx)
            near_goal = np.linalg.norm(pts - self.goal_ft, axis=1) <= self.query_radius_ft
            direct = arc_time_s(pts[near_goal], np.repeat(self.goal_ft[None], near_goal.sum(), 0),
                                np.full(near_goal.sum(), self.params.fast_speed_fps),
                                self.params.climb_speed_fps)
            vals = best[gaps]
            vals[near_goal] = np.minimum(vals[near_goal], direct)     # or straight to the goal
            out[gaps] = vals
        out[~dec.free] = np.nan
        return out


def build_ctg_map(env: Environment, from_ft: ArrayLike, goal_ft: ArrayLike, params: CtgParams,
                  environment: str = "urban") -> CtgMap:
    """Cost-to-go map toward ``goal_ft`` over the window spanning ``from_ft`` and the goal.

    ``environment`` is 'urban' or 'terrain' (the waypoint's kind, which picks
    the decomposition profile). Raises :class:`WindowTooLargeError`,
    :class:`GoalBlockedError`, :class:`GoalUnreachableError` or
    :class:`TerrainCoverageError`.
    """
    a, goal = np.asarray(from_ft, float), np.asarray(goal_ft, float)
    check_goal(env, goal)
    profile = params.profile(environment)
    win = horizontal_window(a, goal, profile, params)
    north, east = np.meshgrid(win.north_ft, win.east_ft, indexing="ij")
    ground = env.terrain.height_ft(north, east, strict=False)
    if np.isnan(ground).all():
        raise TerrainCoverageError("the CTG window lies entirely outside the terrain coverage",
                                   ground.size, (float(north[0, 0]), float(east[0, 0])))
    z = layer_altitudes(float(a[2]), float(goal[2]), float(np.nanmin(ground)), profile, params)
    dec = decompose_on_ground(env, replace(win, z_ft=z), params, ground)
    return solve(dec, env, goal, params)


def check_goal(env: Environment, goal: NDArray) -> None:
    """A goal inside a building or no-fly zone, or below the ground, is an error."""
    g = goal[None, :]
    if env.inside_obstacle(g)[0]:
        names = [n for n, fp, top in zip(env.names, env.footprints, env.tops_ft)
                 if goal[2] <= top and shapely.intersects(fp, shapely.Point(goal[0], goal[1]))]
        raise GoalBlockedError(f"the goal at north {goal[0]:.1f} ft, east {goal[1]:.1f} ft, "
                               f"alt {goal[2]:.1f} ft lies inside {', '.join(names) or 'an obstacle'}")
    ground = env.ground_ft(g)[0]
    if np.isnan(ground):
        raise GoalBlockedError(f"the goal at north {goal[0]:.1f} ft, east {goal[1]:.1f} ft is "
                               "outside the terrain coverage or on a void")
    if goal[2] < ground:
        raise GoalBlockedError(f"the goal altitude {goal[2]:.1f} ft MSL is below the ground "
                               f"({ground:.1f} ft MSL)")


def solve(dec: Decomposition, env: Environment, goal: NDArray, params: CtgParams) -> CtgMap:
    """Graph, goal arcs and the shortest-time search from the goal."""
    idx = np.argwhere(dec.active)
    xyz = dec.positions(idx)
    m = len(xyz)
    speed = np.where(dec.near[dec.active], params.slow_speed_fps, params.fast_speed_fps)
    radius = goal_radius_ft(dec)
    links = np.flatnonzero(np.sum((xyz - goal) ** 2, axis=1) <= radius ** 2)
    if len(links):
        links = links[~env.segment_blocked(np.repeat(goal[None], len(links), 0), xyz[links])]
    if not len(links):
        raise GoalUnreachableError(
            f"no node of the CTG window can reach the goal at north {goal[0]:.1f} ft, east "
            f"{goal[1]:.1f} ft, alt {goal[2]:.1f} ft within {radius:.0f} ft; it may be boxed in "
            "by obstacles or too close to the ground for the node clearance")
    t_goal = arc_time_s(xyz[links], np.repeat(goal[None], len(links), 0), speed[links],
                        params.climb_speed_fps)
    speeds = (params.slow_speed_fps, params.fast_speed_fps, params.climb_speed_fps)
    graph: sp.csr_array | None = None
    if m >= graph_module.IMPLICIT_MIN_NODES:
        dist, pred, n_arcs = implicit_search(dec, idx, *speeds, links, t_goal)
    else:
        graph, n_arcs = build_graph(dec, idx, *speeds, links, t_goal)
        dist, pred = csgraph.dijkstra(graph, directed=True, indices=m, return_predecessors=True)
    nxt = np.where(pred[:m] < 0, -1, pred[:m])
    return CtgMap(dec, env, params, goal, idx, xyz, speed, dist[:m], nxt, graph, n_arcs, radius)


def goal_radius_ft(dec: Decomposition) -> float:
    """Reach of the goal's and of queries' arcs: one coarse diagonal (plus a layer step)."""
    z = dec.window.z_ft
    dz = float(np.max(np.diff(z))) if len(z) > 1 else 0.0
    return 1.01 * float(np.sqrt(2 * dec.window.coarse_ft ** 2 + dz ** 2))
