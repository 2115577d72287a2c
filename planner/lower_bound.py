"""A lower bound on the flight time of each leg, to say how close a flight came to it.

For a leg from point A (the previous waypoint, or the start after its take-off)
to waypoint B, no flight within the vehicle's limits can be faster than:

- **horizontally**, the shortest way from A to B flown at ``max_speed_h_fps``
  with ``max_accel_h`` to speed up and to brake: rest to rest where A or B is a
  hover point (the start, a hover waypoint), at speed where it is a transition
  waypoint (whose arrival margin is taken off the way). The shortest way is a
  straight line for simple and contour waypoints (types 0, 3, 4, 5: flown
  straight) and, for CTG waypoints (1, 2, 6, 7), the exact shortest path in the
  plane around the obstacles that reach above the leg's highest CTG layer,
  grown by the CTG clearance (:func:`shortest_path_ft`: a visibility graph;
  the grown outlines are drawn inside their true round corners, so the path
  is never longer than the true one);
- **vertically**, the climb or descent between A and B at the vertical limits
  and, on contour legs, the climbs and descents the contour band forces on the
  way (:func:`contour_time_s`);
- the take-off's climb (first leg) at the take-off rate.

The bound is the larger of the horizontal and the vertical time (both must be
flown), plus the take-off. A leg that begins at a transition waypoint is also
bounded from the state the flight began it in (:func:`from_entry`), never lower.
It ignores the acceleration lag, the terrain under CTG legs and obstacles added
later, so it is a true lower bound, and a ratio of flown time to it of 1.0 is out
of reach (a leg braking into a hover point
pays the command lag, about tau per speed change).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from .vehicle import POS, VEL
from .visgraph import convex_corners, visibility_edges


@dataclass(frozen=True)
class LegBound:
    """The lower bound of one leg and its parts (s, ft)."""

    bound_s: float
    path_ft: float               # horizontal length of the shortest way
    horizontal_s: float
    vertical_s: float
    takeoff_s: float = 0.0
    # the bound from any state at the leg's start (``bound_s`` is from the state the
    # flight began the leg in, when it is known: never lower); None: the same
    free_entry_s: float | None = None
    entry_speed_fps: float | None = None


@dataclass(frozen=True)
class Kinematics:
    """The limits the bound flies at."""

    speed_h_fps: float
    accel_h_fps2: float
    climb_fps: float             # > 0
    descent_fps: float           # > 0
    accel_z_fps2: float          # > 0


def min_time_s(distance_ft: float, speed: float, accel: float, start_rest: bool,
               end_rest: bool) -> float:
    """Least time over ``distance_ft`` with |v| <= speed, |a| <= accel, from/to rest or not."""
    d = max(float(distance_ft), 0.0)
    n = int(start_rest) + int(end_rest)
    if n == 0 or d == 0.0:
        return d / speed
    if d >= n * speed * speed / (2 * accel):
        return d / speed + n * speed / (2 * accel)
    return 2 * np.sqrt(d / accel) if n == 2 else float(np.sqrt(2 * d / accel))


def min_time_from_s(distance_ft: float, speed: float, accel: float, start_speed: float,
                    end_rest: bool) -> float:
    """Least time over ``distance_ft`` of way with |v| <= speed, |a| <= accel, starting at
    ``start_speed`` (along the way: the most favourable direction), ending at rest or not.

    The speed along the way changes no faster than the acceleration, and the way is
    at least ``distance_ft`` long, so a vehicle too fast to stop short passes the end
    and comes back: at least the time to stop (``start_speed / accel``).
    """
    d, v0 = max(float(distance_ft), 0.0), min(max(float(start_speed), 0.0), speed)
    if not end_rest:
        run = (speed * speed - v0 * v0) / (2 * accel)        # speeding up to the limit
        if d >= run:
            return (speed - v0) / accel + (d - run) / speed
        return float(np.sqrt(v0 * v0 + 2 * accel * d) - v0) / accel
    if v0 * v0 >= 2 * accel * d:
        return v0 / accel
    peak2 = (v0 * v0 + 2 * accel * d) / 2                     # speed up, then brake to rest
    if peak2 <= speed * speed:
        vp = float(np.sqrt(peak2))
        return (2 * vp - v0) / accel
    cruise = d - (2 * speed * speed - v0 * v0) / (2 * accel)
    return (2 * speed - v0) / accel + cruise / speed


MAX_GRAPH_CORNERS = 500     # visibility graph size cap (pairs grow as its square)


def shortest_path_ft(a: NDArray, b: NDArray, obstacles: list[shapely.Polygon]) -> float:
    """Shortest horizontal path from ``a`` to ``b`` around ``obstacles``: a visibility graph
    over the obstacles' convex corners (a shortest path bends at no other). Points inside
    an obstacle see through it; courtyards count as filled unless an end is in one.

    Only obstacles that can touch a path of length L matter: those with
    dist(a, g) + dist(b, g) <= L (the ellipse of foci a, b). Starting from L a
    little above |ab|, the search adds them nearest first and grows L to the path
    found until the path is no longer than L, which makes it exact. A city can
    need more corners than :data:`MAX_GRAPH_CORNERS`; then the path with the
    nearest obstacles is returned, which is shorter than or equal to the exact
    one: still a lower bound.
    """
    a, b = np.asarray(a, float)[:2], np.asarray(b, float)[:2]
    straight = float(np.linalg.norm(b - a))
    if not obstacles:
        return straight
    union = shapely.union_all(obstacles)
    parts = [shapely.Polygon(g.exterior) for g in (union.geoms if hasattr(union, "geoms") else [union])
             if isinstance(g, shapely.Polygon)]
    pa, pb = shapely.Point(a), shapely.Point(b)
    parts = [g for g in parts if not (g.contains(pa) or g.contains(pb))]
    if not parts:
        return straight
    near = shapely.distance(parts, pa) + shapely.distance(parts, pb)
    order = np.argsort(near, kind="stable")
    corners = [convex_corners(parts[k]) for k in order]
    budget = np.cumsum([len(c) for c in corners]) <= MAX_GRAPH_CORNERS
    limit = straight * 1.25 + 1.0
    while True:
        take = int(np.count_nonzero((near[order] <= limit) & budget))
        path = _visibility_path(a, b, [parts[k] for k in order[:take]], corners[:take])
        done = take == len(parts) or near[order[take]] > path or not budget[take]
        if done:
            return path
        limit = max(path, limit * 1.5)


def _visibility_path(a: NDArray, b: NDArray, parts: list[shapely.Polygon],
                     corners: list[NDArray]) -> float:
    if not parts:
        return float(np.linalg.norm(b - a))
    _, g = visibility_graph(a, b, parts, corners)
    d = dijkstra(g, indices=0)
    return float(d[1]) if np.isfinite(d[1]) else float(np.linalg.norm(b - a))


def visibility_graph(a: NDArray, b: NDArray, parts: list[shapely.Polygon],
                     corners: list[NDArray]) -> tuple[NDArray, csr_array]:
    """(points, graph): ``a`` (node 0), ``b`` (node 1) and ``corners``, joined where the
    straight way between two of them crosses none of ``parts``, weighted by its length."""
    pts = np.vstack([a[None], b[None], *corners])
    return pts, visibility_edges(pts, [g.buffer(-1e-3) for g in parts])


def vertical_time_s(dz_ft: float, k: Kinematics, start_rest: bool, end_rest: bool,
                    start_vz_fps: float | None = None) -> float:
    """The climb (dz > 0) or descent at the vertical limits; from ``start_vz_fps`` when
    given (a start moving away from the target counts as rest, which is sooner)."""
    rate = k.climb_fps if dz_ft >= 0 else k.descent_fps
    if start_vz_fps is None:
        return min_time_s(abs(dz_ft), rate, k.accel_z_fps2, start_rest, end_rest)
    toward = max(float(start_vz_fps) * (1.0 if dz_ft >= 0 else -1.0), 0.0)
    return min_time_from_s(abs(dz_ft), rate, k.accel_z_fps2, toward, end_rest)


def contour_time_s(s_ft: NDArray, ground_ft: NDArray, height_ft: float, minus_ft: float,
                   plus_ft: float, k: Kinematics, start_rest: bool = False,
                   end_rest: bool = False) -> float:
    """Least time along a contour line: the altitude must stay inside the band
    [ground + height - minus, ground + height + plus] at every sample, the vertical
    speed inside its limits and the horizontal speed and acceleration inside theirs.

    With T_i the time the vehicle passes sample i and b_i its speed there squared:
    T_j - T_i >= need_ij / vz for every pair (need_ij the least altitude change
    between the bands at i and j), |b_(i+1) - b_i| <= 2 a ds, b <= V^2, rest at a
    hover end, and T_(i+1) - T_i >= g(b_i, b_(i+1)), the least time over the
    segment between those speeds (speed up, hold V, brake), and b_i + b_j <=
    2 (ds_ij / c_ij)^2 + 2 a ds_ij for a pair of time c_ij (somewhere between them the
    speed is at most ds_ij / c_ij, and the vehicle can brake to it and speed up from it
    no faster than a allows). g is convex (the
    integral of 1 / min(V, sqrt(b_i + 2 a x), sqrt(b_(i+1) + 2 a (ds - x))), one over
    a concave function), so its tangent planes lie under it and the linear program
    over any set of them is a relaxation: its optimum is a lower bound however few
    planes it has. The planes are added where the solution cuts under g, until it
    no longer does (:func:`_contour_lp`). Only the vertical acceleration is left out.
    """
    s, g = np.asarray(s_ft, float), np.asarray(ground_ft, float)
    ok = np.isfinite(g)
    s, g = s[ok], g[ok]
    if len(s) < 2:
        return 0.0
    lo, hi = g + height_ft - minus_ft, g + height_ft + plus_ft
    up = np.maximum(lo[None, :] - hi[:, None], 0.0) / k.climb_fps       # from i to j climbing
    down = np.maximum(lo[:, None] - hi[None, :], 0.0) / k.descent_fps
    need = np.triu(np.maximum(up, down), 1)
    return _contour_lp(s, _binding_pairs(s, need, k.speed_h_fps), k, start_rest, end_rest)


def _binding_pairs(s: NDArray, need_s: NDArray, speed: float) -> tuple[NDArray, NDArray, NDArray]:
    """(i, j, need) of the pairs whose vertical time can bind: more than the way at full
    speed and more than any pair inside them (a pair inside an interval holds for it)."""
    n = len(s)
    inner = np.zeros(n)                     # the largest need inside [i, i + L - 1]
    rows_i, rows_j = [], []
    for length in range(1, n):
        i = np.arange(n - length)
        c = need_s[i, i + length]
        sub = np.maximum(inner[:n - length], inner[1:n - length + 1])
        keep = (c > sub + 1e-9) & (c > (s[i + length] - s[i]) / speed + 1e-9)
        rows_i.append(i[keep])
        rows_j.append(i[keep] + length)
        inner = np.maximum(c, sub)
    i, j = np.concatenate(rows_i), np.concatenate(rows_j)
    return i, j, need_s[i, j]


def segment_time_s(b1: NDArray, b2: NDArray, ds: NDArray, speed: float, accel: float
                   ) -> tuple[NDArray, NDArray, NDArray]:
    """(t, dt/db1, dt/db2): the least time over ``ds`` from speed sqrt(b1) to sqrt(b2)
    (|b1 - b2| <= 2 a ds) with |v| <= speed and |a| <= accel; b > 0 for the slopes."""
    v1, v2 = np.sqrt(b1), np.sqrt(b2)
    peak2 = (b1 + b2) / 2 + accel * ds
    tri = peak2 <= speed * speed
    vp = np.sqrt(np.minimum(peak2, speed * speed))
    t = np.where(tri, (2 * vp - v1 - v2) / accel,
                 (2 * speed - v1 - v2) / accel + ds / speed
                 - (2 * speed * speed - b1 - b2) / (2 * accel * speed))
    top = np.where(tri, 1 / vp, 1 / speed)
    return t, (top - 1 / v1) / (2 * accel), (top - 1 / v2) / (2 * accel)


CONTOUR_LP_ROUNDS = 40
CONTOUR_LP_TOL = 5e-4


def _contour_lp(s: NDArray, pairs: tuple[NDArray, NDArray, NDArray], k: Kinematics,
                start_rest: bool, end_rest: bool) -> float:
    """The relaxation of :func:`contour_time_s`, its tangent planes added round by round.
    Variables: T (n), b (n); minimise T_(n-1)."""
    n, v, a = len(s), k.speed_h_fps, k.accel_h_fps2
    ds = np.diff(s)
    seg = np.arange(n - 1)
    pi, pj, pc = pairs
    # fixed rows: the pairs, |b_(i+1) - b_i| <= 2 a ds
    rows = [(np.r_[pi, pj], np.r_[np.arange(len(pi)), np.arange(len(pi))],
             np.r_[np.ones(len(pi)), -np.ones(len(pi))], -pc)]
    # a pair's time c over ds: somewhere between them the speed is at most ds / c, and it
    # cannot have braked from or sped up to more than that: b_i + b_j <= 2 (ds/c)^2 + 2 a ds
    span = s[pj] - s[pi]
    rows.append((np.r_[n + pi, n + pj], np.r_[np.arange(len(pi)), np.arange(len(pi))],
                 np.ones(2 * len(pi)), 2 * (span / pc) ** 2 + 2 * a * span))
    for sign in (1.0, -1.0):
        rows.append((np.r_[n + seg + 1, n + seg], np.r_[seg, seg], np.r_[sign * np.ones(n - 1),
                     -sign * np.ones(n - 1)], 2 * a * ds))
    bounds = [(0.0, 0.0)] + [(0.0, None)] * (n - 1) + [(0.0, v * v)] * n
    if start_rest:
        bounds[n] = (0.0, 0.0)
    if end_rest:
        bounds[2 * n - 1] = (0.0, 0.0)
    cost = np.zeros(2 * n)
    cost[n - 1] = 1.0
    grid = (v * np.array([0.05, 0.25, 0.5, 0.75, 1.0])) ** 2
    cuts_b1 = np.repeat(grid, n - 1)
    cuts_b2, cuts_seg = cuts_b1.copy(), np.tile(seg, len(grid))
    best = float(np.sum(ds)) / v
    for _ in range(CONTOUR_LP_ROUNDS):
        res = _solve_lp(cost, rows, _cut_rows(n, cuts_seg, cuts_b1, cuts_b2, ds, v, a), bounds)
        if res is None:
            return best
        best = max(best, float(res[n - 1]))
        t_seg = np.diff(res[:n])
        b = np.clip(res[n:], 0.25, v * v)
        g, _, _ = segment_time_s(b[:-1], b[1:], ds, v, a)
        short = g - t_seg > 1e-4
        # every round's optimum is a bound; stop once the solution cuts under g by less
        # than 0.05 % of the time in all (the next rounds add about as little)
        if not short.any() or float(np.sum((g - t_seg).clip(0))) <= CONTOUR_LP_TOL * best:
            break
        cuts_seg = np.r_[cuts_seg, seg[short]]
        cuts_b1, cuts_b2 = np.r_[cuts_b1, b[:-1][short]], np.r_[cuts_b2, b[1:][short]]
    return best


def _cut_rows(n: int, seg: NDArray, b1: NDArray, b2: NDArray, ds: NDArray, v: float,
              a: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """T_(k+1) - T_k >= g(b^) + g1 (b_k - b1^) + g2 (b_(k+1) - b2^), as <= rows."""
    b2 = np.clip(b2, np.maximum(b1 - 2 * a * ds[seg], 0.25), b1 + 2 * a * ds[seg])
    g, g1, g2 = segment_time_s(b1, b2, ds[seg], v, a)
    m = np.arange(len(seg))
    cols = np.r_[seg, seg + 1, n + seg, n + seg + 1]
    vals = np.r_[np.ones(len(seg)), -np.ones(len(seg)), g1, g2]
    return cols, np.r_[m, m, m, m], vals, g1 * b1 + g2 * b2 - g


def _solve_lp(cost: NDArray, fixed: list, cuts: tuple, bounds: list) -> NDArray | None:
    from scipy.optimize import linprog
    from scipy.sparse import coo_array, vstack

    blocks, rhs = [], []
    for cols, r, vals, b in [*fixed, cuts]:
        blocks.append(coo_array((vals, (r, cols)), shape=(len(b), len(cost))))
        rhs.append(b)
    res = linprog(cost, A_ub=vstack(blocks).tocsr(), b_ub=np.concatenate(rhs), bounds=bounds,
                  method="highs")
    return res.x if res.status == 0 else None


def leg_bound(a_ft: NDArray, b_ft: NDArray, k: Kinematics, start_rest: bool, end_rest: bool,
              margin_start_ft: float = 0.0, margin_end_ft: float = 0.0,
              obstacles: list[shapely.Polygon] | None = None,
              contour: tuple[NDArray, NDArray, float, float, float] | None = None,
              takeoff_s: float = 0.0) -> LegBound:
    """The bound of one leg from ``a_ft`` to ``b_ft`` (north, east, alt)."""
    a, b = np.asarray(a_ft, float), np.asarray(b_ft, float)
    path = shortest_path_ft(a, b, obstacles or [])
    d = max(path - margin_start_ft - margin_end_ft, 0.0)
    th = min_time_s(d, k.speed_h_fps, k.accel_h_fps2, start_rest, end_rest)
    tv = vertical_time_s(float(b[2] - a[2]), k, start_rest, end_rest)
    if contour is not None:
        tv = max(tv, contour_time_s(*contour, k, start_rest, end_rest))
    return LegBound(max(th, tv) + takeoff_s, path, th, tv, takeoff_s)


def from_entry(free: LegBound, a_ft: NDArray, entry_ft: NDArray, entry_v_fps: NDArray,
               b_ft: NDArray, k: Kinematics, end_rest: bool, margin_end_ft: float) -> LegBound:
    """The bound of a leg from the state the flight began it in (position ``entry_ft``,
    velocity ``entry_v_fps``), never below ``free`` (the bound from any start).

    Both are true lower bounds; this one is for this flight: a transition waypoint
    passed slowly, or where the way turns back, leaves the next leg no flying start
    (Helsinki's KLUUVI, at the end of a cul-de-sac). The previous leg's own bound
    allowed it the fastest arrival, so a slow arrival still counts there, and the
    mission's bound sums the ``free`` bounds.

    The way from the entry is at least ``free``'s from the leg's start ``a_ft`` less
    the distance between them (the triangle inequality: no second visibility graph,
    1-2 s on Helsinki's legs) and at least the straight line.
    """
    a, p, b, v = (np.asarray(z, float) for z in (a_ft, entry_ft, b_ft, entry_v_fps))
    path = max(free.path_ft - float(np.linalg.norm(p[:2] - a[:2])),
               float(np.linalg.norm(b[:2] - p[:2])))
    speed = float(np.hypot(v[0], v[1]))
    th = min_time_from_s(max(path - margin_end_ft, 0.0), k.speed_h_fps, k.accel_h_fps2, speed,
                         end_rest)
    tv = vertical_time_s(float(b[2] - p[2]), k, False, end_rest, start_vz_fps=float(v[2]))
    bound = max(th, tv)
    if bound <= free.bound_s:
        return replace(free, free_entry_s=free.bound_s, entry_speed_fps=speed)
    return LegBound(bound, path, th, tv, 0.0, free.bound_s, speed)


def kinematics(p) -> Kinematics:
    """The bound's limits from a parameter set (``planner.vehicle``)."""
    v = p.vehicle
    return Kinematics(v.max_speed_h_fps, max(v.max_accel_h_hover_fps2, v.max_accel_h_cruise_fps2),
                      v.max_speed_z_fps, -v.min_speed_z_fps,
                      max(v.max_accel_z_fps2, -v.min_accel_z_fps2))


def counted_footprints(world, wp, leg_from: NDArray, b: NDArray) -> list[shapely.Polygon]:
    """The footprints the CTG map of the leg from ``leg_from`` to waypoint ``wp`` (at ``b``)
    counts: those whose top, grown by the clearance, reaches above the map's top layer
    (terrain.lattice.layer_altitudes; its lowest layer is at most the lower end's ground
    plus the terrain clearance). ``leg_from`` is the leg's start on the ground for the
    first leg: the map's layers do not reach the take-off's height."""
    c = world.mission.params.ctg
    ground_ab = world.terrain.height_ft(np.array([leg_from[0], b[0]]),
                                        np.array([leg_from[1], b[1]]), strict=False)
    top = max(max(leg_from[2], b[2]) + c.profile(wp.type.environment).vertical_margin_ft,
              float(np.nanmin(ground_ab)) + c.terrain_clearance_ft)
    env = world.env
    return [fp for fp, t in zip(env.footprints, env.tops_ft) if t + c.clearance_ft > top]


def mission_leg_bound(world, index: int, entry: NDArray | None = None) -> LegBound:
    """The bound of the leg to waypoint ``index`` of ``world.mission`` (from the previous
    waypoint, or from the start and its take-off), over the world as it is now; with
    ``entry`` (the state the flight began the leg in: position, velocity), also from that
    state (:func:`from_entry`)."""
    m = world.mission
    p, g = m.params, m.params.guidance
    k = kinematics(p)
    wp = m.waypoints[index]
    b = world.position_ft(wp)
    takeoff_s = 0.0
    if index == 0:
        a = world.position_ft(m.start)
        leg_from = a                 # the CTG map's layers are the leg's, from the start
        ground = float(world.terrain.height_ft(m.start.north_ft, m.start.east_ft))
        if m.takeoff.value != "none":
            tp = p.takeoff
            fast = m.takeoff.value == "fast"
            height, rate = (tp.fast_height_ft, tp.fast_climb_fps) if fast else \
                (tp.normal_height_ft, tp.normal_climb_fps)
            takeoff_s = max(height - g.hover_margin_z_ft, 0.0) / rate
            a = np.array([a[0], a[1], max(a[2], ground + height)])
        start_rest, margin_start = True, 0.0
    else:
        prev = m.waypoints[index - 1]
        a = leg_from = world.position_ft(prev)
        start_rest = prev.type.hover
        margin_start = g.hover_margin_h_ft if start_rest else g.transition_margin_h_ft
    end_rest = wp.type.hover
    margin_end = g.hover_margin_h_ft if end_rest else g.transition_margin_h_ft
    obstacles, contour = None, None
    if wp.type.uses_ctg:
        # grown outlines inside their round corners (chords): never longer than the truth
        obstacles = [shapely.buffer(fp, p.ctg.clearance_ft, quad_segs=2)
                     for fp in counted_footprints(world, wp, leg_from, b)]
    elif wp.type.environment == "contour":
        n = max(int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / p.contour.sample_ft)), 1)
        pts = a[:2] + np.outer(np.linspace(0, 1, n + 1), b[:2] - a[:2])
        ground = world.terrain.height_ft(pts[:, 0], pts[:, 1], strict=False)
        height = float(b[2] - world.terrain.height_ft(wp.north_ft, wp.east_ft))
        s = np.linalg.norm(pts - a[:2], axis=1)
        contour = (s, ground, height, p.contour.margin_minus_ft, p.contour.margin_plus_ft)
    free = leg_bound(a, b, k, start_rest, end_rest, margin_start, margin_end, obstacles,
                     contour, takeoff_s)
    if entry is None or index == 0:
        return free
    x = np.asarray(entry, float)
    return from_entry(free, a, x[POS], x[VEL], b, k, end_rest, margin_end)
