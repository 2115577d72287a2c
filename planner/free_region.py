"""A convex region of free space around the sight line (``local_goal.corridor: region``).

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
from .local_goal import LocalGoal
from .tasks import Corridor
from .vehicle import POS, VNE, VehicleModel, vehicle_lag_s


def free_region(env: Environment, a_ft: NDArray, b_ft: NDArray, reach_ft: float,
                clearance_ft: float, aim_z_ft: float | None = None,
                stop_ft: NDArray | None = None, stop_margin_ft: float = 0.0) -> Corridor | None:
    """The half-planes around the segment ``a_ft`` -> ``b_ft`` (3-D, ft) that keep the
    CTG clearance from every obstacle within ``reach_ft`` of ``a_ft`` reaching the
    segment's lower end (less the clearance); None when no obstacle is that near.

    Each half-plane holds the whole segment (those of obstacles nearer than the
    clearance pass through the segment's nearest point instead), so the region is
    never empty; an obstacle the segment crosses is left out (the sight line is
    checked clear before, with the same clearance).

    The roofs in the region give it a floor (:func:`roof_floor`) where a plan could
    come down to them: where a roof's clearance reaches within the clearance of the
    lowest of the line's ends and ``aim_z_ft`` (the altitude the plan aims at, when it
    is not ``b_ft``'s: a goal past a turn).

    ``stop_ft``: where the vehicle at ``a_ft`` comes to a stop braking straight on. Where
    the line's region cuts that way short (a wall just ahead of a fast vehicle whose line
    turns away from its way), the half-planes hold the way too, up to the clearance of a
    wall across it, with the line or as much of it as an obstacle between the two leaves
    (:func:`_stop_hull`): a plan can always brake inside the region, as far as it can.
    Otherwise no plan keeps the region, and nothing in the objective keeps it off the wall.
    A cut of at most ``stop_margin_ft`` (what braking at the vehicle's limit saves on the
    stop) leaves the line's region as it is.
    """
    a, b = np.asarray(a_ft, float), np.asarray(b_ft, float)
    low = min(a[2], b[2]) - clearance_ft
    _, near, _ = env.near_pairs(a[None], reach_ft + clearance_ft)
    near = np.unique(near)
    if not len(near):
        return None
    parts, owner = env.convex_parts()
    seg = shapely.LineString([a[:2], b[:2]]) if np.any(a[:2] != b[:2]) else shapely.Point(a[:2])
    mine = np.isin(owner, near)
    arr, tops = parts[mine], env.tops_ft[owner[mine]]
    walls = tops >= low
    dist = shapely.distance(seg, arr)
    normals, offsets = _walls(seg, arr, dist, walls & (dist > 1e-6)
                              & (dist <= reach_ft + clearance_ft), clearance_ft)
    if stop_ft is not None and normals:
        stop = _clipped_stop(a, np.asarray(stop_ft, float), arr[walls], clearance_ft)
        if float(np.max(np.array(normals) @ stop[:2] - np.array(offsets))) > stop_margin_ft:
            seg = _stop_hull(seg, a, b, stop, arr[walls], clearance_ft)   # the line's region cuts the stop
            dist = shapely.distance(seg, arr)
            normals, offsets = _walls(seg, arr, dist, walls & (dist > 1e-6)
                                      & (dist <= reach_ft + clearance_ft), clearance_ft)
    # the roofs a plan in the region could come down to, however far from the line (a
    # plan aiming lower, at a turn's goal past the corner, cuts across them): below the
    # walls' height or crossed by the line, their clearance above the lowest the plan aims
    # at less the clearance, and not beyond a wall by the clearance
    lowest = min(a[2], b[2], np.inf if aim_z_ft is None else aim_z_ft) - clearance_ft
    under = (np.isfinite(tops) & (tops + clearance_ft > lowest) & ((tops < low) | (dist <= 1e-6))
             & (dist <= reach_ft + clearance_ft))
    if under.any() and len(normals):
        corners, of = shapely.get_coordinates(arr[under], return_index=True)
        starts = np.flatnonzero(np.r_[True, of[1:] != of[:-1]])
        beyond = np.zeros(int(under.sum()), bool)
        for n, off in zip(normals, offsets):
            beyond |= np.minimum.reduceat(corners @ n, starts) >= off + clearance_ft - 1e-6
        under[np.flatnonzero(under)[beyond]] = False
    floor = roof_floor(a, b, arr[under], tops[under], clearance_ft) if under.any() else None
    if not len(normals):
        return None if floor is None else Corridor(np.zeros((0, 2)), np.zeros(0), floor)
    return Corridor(np.array(normals), np.array(offsets), floor)


GOAL_SHARES = (1.0, 0.5, 0.25, 0.0)     # of the sight line, tried in turn with the stop


def _clipped_stop(a: NDArray, stop: NDArray, walls: NDArray, clearance_ft: float) -> NDArray:
    """The straight stop from ``a``, cut where it comes within the clearance of ``walls``."""
    way = stop[:2] - a[:2]
    length = float(np.hypot(*way))
    if not len(walls) or length <= STOP_STEP_FT:
        return stop
    f = np.arange(STOP_STEP_FT, length + STOP_STEP_FT, STOP_STEP_FT) / length
    pts = shapely.points(a[:2] + np.minimum(f, 1.0)[:, None] * way)
    near = np.min(shapely.distance(pts[:, None], walls[None, :]), axis=1) < clearance_ft
    if not near.any():
        return stop
    k = int(np.argmax(near))
    return a + (0.0 if k == 0 else float(f[k - 1])) * np.r_[way, 0.0]


def _stop_hull(seg: shapely.Geometry, a: NDArray, b: NDArray, stop: NDArray, walls: NDArray,
               clearance_ft: float) -> shapely.Geometry:
    """The convex hull of the start, the stop and the sight line (or its first half or
    quarter, or none of it) that comes no nearer to any of ``walls`` than the clearance (or
    than the line itself does): a plan can brake inside it. The line when none does."""
    need = np.minimum(clearance_ft, shapely.distance(seg, walls)) - 1e-6 if len(walls) else None
    for share in GOAL_SHARES:
        g = a[:2] + share * (b[:2] - a[:2])
        hull = shapely.MultiPoint([a[:2], g, stop[:2]]).convex_hull
        if need is None or np.all(shapely.distance(hull, walls) >= need):
            return hull
    return seg


STOP_STEP_FT = 5.0


def sight_region(env: Environment, xp: NDArray, lg: LocalGoal, reach: float, clearance_ft: float,
                 vehicle: VehicleModel, brake_fps2: float, heading: NDArray | None,
                 hold_stop: bool = True) -> Corridor | None:
    """The sight line's free region; with ``hold_stop``, holding the vehicle's straight stop
    at ``brake_fps2`` where the line's region cuts that short by more than braking at the
    vehicle's limit would save.

    The planner holds the stop when it flies with a sensor: a sighting can turn the route
    away from the vehicle's way at once (the U of ``u_trap`` seen across the way), and
    without the stop in its region the plan is pushed by its goal through the block just
    seen. In a city known from the start the route does not turn away from the vehicle at
    once, and the line's region alone is kept (docs/design.md: what the stop does there).
    """
    aim = None if lg.beyond_ft is None else float(lg.beyond_ft[2])
    if not hold_stop:
        return free_region(env, xp[POS], lg.goal_ft, reach, clearance_ft, aim)
    lag = vehicle_lag_s(vehicle, vertical=False)
    stop = stop_ahead_ft(xp, brake_fps2, lag)
    hardest = stop_ahead_ft(xp, hardest_braking_fps2(vehicle, heading), lag)
    return free_region(env, xp[POS], lg.goal_ft, reach, clearance_ft, aim, stop,
                       float(np.linalg.norm(stop[:2] - hardest[:2])))


def hardest_braking_fps2(vehicle: VehicleModel, heading: NDArray | None) -> float:
    """The vehicle's hardest horizontal braking, ft/s^2 (the estimated push counted)."""
    return vehicle.braking_fps2(min(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2),
                                heading)


def stop_ahead_ft(xp: NDArray, brake_fps2: float, lag_s: float) -> NDArray:
    """Where the vehicle at ``xp`` stops braking straight on at ``brake_fps2`` after the
    command lag (its altitude kept)."""
    v = np.asarray(xp[VNE], float)
    speed = float(np.hypot(*v))
    if speed < 1e-6 or brake_fps2 <= 0:
        return np.asarray(xp[POS], float)
    d = speed * lag_s + speed * speed / (2.0 * brake_fps2)
    return np.asarray(xp[POS], float) + np.r_[v / speed * d, 0.0]


def _walls(seg: shapely.Geometry, parts: NDArray, dist: NDArray, keep: NDArray,
           clearance_ft: float) -> tuple[list[NDArray], list[float]]:
    """The half-planes of the ``keep`` parts, nearest first, each through the part's point
    nearest the line moved toward it by the clearance (or through the line's nearest
    point), skipping parts already beyond one by the clearance."""
    arr, dist = parts[keep], dist[keep]
    normals: list[NDArray] = []
    offsets: list[float] = []
    if not len(arr):
        return normals, offsets
    corners, of = shapely.get_coordinates(arr, return_index=True)
    starts = np.flatnonzero(np.r_[True, of[1:] != of[:-1]])
    near = shapely.get_coordinates(shapely.shortest_line(seg, arr)).reshape(-1, 2, 2)
    out = np.zeros(len(arr), bool)        # beyond a half-plane by the clearance already
    for k in np.argsort(dist, kind="stable"):
        if out[k]:
            continue
        p_seg, p_obs = near[k]
        n = (p_obs - p_seg) / dist[k]
        off = float(max(n @ p_obs - clearance_ft, n @ p_seg))
        normals.append(n)
        offsets.append(off)
        out |= np.minimum.reduceat(corners @ n, starts) >= off + clearance_ft - 1e-6
    return normals, offsets


MAX_FLOOR_SLOPE = 2.0           # ft per ft: a floor steeper than this is no plane to fly over


def roof_floor(a: NDArray, b: NDArray, parts: NDArray, tops_ft: NDArray, clearance_ft: float
               ) -> tuple[NDArray, float]:
    """The floor the plan keeps over the roofs ``parts`` (tops ``tops_ft``) beside or under
    the sight line ``a`` -> ``b``: a plane z >= g . (north, east) + c, returned as
    (c3, offset) for c3 . (north, east, up) <= offset.

    The lowest plane (in the mean over the roofs' corners) that lies on or under both
    ends of the line, so that the line and the plan's start hold it, and ``clearance_ft``
    over every roof, at every corner of its footprint grown by the clearance: so over
    the whole grown footprint, wherever the plan crosses it (behind the line's start
    too, as a plan cutting a corner does). A small linear programme (HiGHS, through
    SciPy); where no plane does it, :func:`line_floor`. Beyond the thesis: its MILP has
    no obstacles and its CTG map keeps the clearance only at its nodes.
    """
    from scipy.optimize import linprog

    grown = shapely.buffer(parts, clearance_ft, join_style="mitre")
    corners, of = shapely.get_coordinates(grown, return_index=True)
    need = (np.asarray(tops_ft, float) + clearance_ft)[of]
    # variables (g_n, g_e, c): floor(p) = g . p + c
    ends = np.array([[a[0], a[1], 1.0], [b[0], b[1], 1.0]])
    rows = np.vstack([ends, -np.column_stack([corners, np.ones(len(corners))])])
    rhs = np.r_[a[2], b[2], -need]
    cost = np.r_[corners.mean(axis=0), 1.0]
    bounds = [(-MAX_FLOOR_SLOPE, MAX_FLOOR_SLOPE)] * 2 + [(None, None)]
    res = linprog(cost, A_ub=rows, b_ub=rhs, bounds=bounds, method="highs")
    if res.status != 0:
        return line_floor(a, b, parts, tops_ft, clearance_ft)
    gn, ge, c = (float(v) for v in res.x)
    return np.array([gn, ge, -1.0]), -c


def line_floor(a: NDArray, b: NDArray, parts: NDArray, tops_ft: NDArray, clearance_ft: float
               ) -> tuple[NDArray, float]:
    """A floor through the sight line ``a`` -> ``b`` over the roofs it passes over or beside
    (within the clearance): the half-space above the line's vertical plane profile,
    z >= z(s) - delta, extended across it (s: the distance along the line).

    ``delta`` lowers the floor as far as it can while every roof, over the whole length
    its footprint (grown by the clearance) spans along the line, stays ``clearance_ft``
    under it; never below 0, so the sight line itself always lies on or above the floor
    (it was checked clear with the same clearance, and the plan starts on it). Returns
    (c, offset) for c . (north, east, up) <= offset. Beyond the thesis: its MILP has no
    obstacles and its CTG map keeps the clearance only at its nodes.
    """
    d = b[:2] - a[:2]
    length = float(np.hypot(*d))
    need = tops_ft + clearance_ft
    if length < 1e-6:                              # straight up or down over the roofs
        z = float(min(a[2], b[2]))
        return np.array([0.0, 0.0, -1.0]), -min(z, float(need.max()))
    u = d / length
    slope = (float(b[2]) - float(a[2])) / length
    corners, of = shapely.get_coordinates(parts, return_index=True)
    s = (corners - a[:2]) @ u
    lo = np.full(len(parts), np.inf)
    hi = np.full(len(parts), -np.inf)
    np.minimum.at(lo, of, s)
    np.maximum.at(hi, of, s)
    lo, hi = np.clip(lo - clearance_ft, 0.0, length), np.clip(hi + clearance_ft, 0.0, length)
    lowest = float(a[2]) + slope * np.where(slope < 0, hi, lo)     # the line's lowest over each span
    delta = max(float((lowest - need).min()), 0.0)
    # z >= a_z - delta + slope * u . (p - a)  <=>  slope u . p - z <= slope u . a - a_z + delta
    return np.array([slope * u[0], slope * u[1], -1.0]), float(slope * (u @ a[:2]) - a[2] + delta)
