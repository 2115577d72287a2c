"""The local waypoint of each planning step and its speed bound (thesis §2.4.1, §4.3.2).

CTG waypoints (types 1, 2, 6, 7): from the predicted position follow the
cost-to-go descent (the chain of next nodes) up to the edge of the largest
obstacle-free disc around the vehicle, or up to the distance the horizon can
cover, whichever is nearer; the point reached is the MILP's goal. The MILP
itself knows no obstacle: inside the free disc the straight way is safe, and
the CTG map carries the rest of the route.

Contour waypoints (types 4, 5): at most ``lookahead_ft`` ahead on the line to
the waypoint, at the waypoint's height above the ground there.

Either way the step's speed bound is the §2.4.1 table read at the distance
to the local waypoint (``speed_limit``: ``VehicleModel.speed_limit_fps``).
:func:`sight_local_goal` (``local_goal.rule: sight``) is the alternative
to the free disc: the farthest point of the route in sight, its bound the
speed from which the vehicle stops there after its command lag.
Toward a hover waypoint the sequencer also caps it with the braking speed
for the distance left along the route (:func:`approach_speed_fps`): the
table alone, read at a local waypoint short of the goal, lets the vehicle
arrive too fast to stop when the goal enters the free disc late.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..terrain.obstacles import Environment


class Route(Protocol):
    """What the local-waypoint rules read: a CTG map (``terrain.ctg.CtgMap``) or a
    visibility route (``planner.visibility.VisibilityRoute``)."""

    @property
    def env(self) -> Environment: ...

    def path_to_goal(self, point) -> NDArray: ...


@dataclass(frozen=True)
class LocalGoal:
    """The goal of one solve: where, how fast at most, and why there."""

    goal_ft: NDArray               # (3,) north, east, alt MSL
    max_speed_fps: float           # from the distance/speed table
    distance_ft: float             # from the predicted position
    disc_radius_ft: float          # radius of the free disc (inf for straight legs)
    final: bool                    # the goal is the waypoint itself
    remaining_ft: float = np.inf   # along the route, from the predicted position to the waypoint
    # ``sight`` past a turn: the farthest point of the route in sight of ``goal_ft``
    # (None: none past it, or not asked), and the way to it through ``goal_ft``, ft
    beyond_ft: NDArray | None = None
    beyond_way_ft: float = np.nan
    beyond_final: bool = False
    beyond_speed_fps: float = np.nan   # the speed bound of a plan aimed at ``beyond_ft``


def point_along(path: NDArray, start: NDArray, radius_ft: float) -> tuple[NDArray, bool]:
    """The last point of ``path`` within ``radius_ft`` (horizontally) of ``start``.

    The polyline is cut where it first leaves the disc; returns the point and
    whether the path's end (the goal) lies inside the disc.
    """
    d = np.linalg.norm(path[:, :2] - start[:2], axis=1)
    outside = np.flatnonzero(d > radius_ft + 1e-9)
    if not len(outside):
        return path[-1], True
    k = int(outside[0])
    if k == 0:
        return path[0], False
    a, b = path[k - 1], path[k]
    # solve |a + s (b - a) - start|_h = radius for s in [0, 1]
    ab, ap = (b - a)[:2], (a - start)[:2]
    qa, qb, qc = ab @ ab, 2 * ab @ ap, ap @ ap - radius_ft ** 2
    s = 0.0 if qa <= 0 else (-qb + np.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
    return a + np.clip(s, 0.0, 1.0) * (b - a), False


def along(path: NDArray, s_ft: NDArray) -> NDArray:
    """Points of the polyline ``path`` at arc lengths ``s_ft`` (clipped to its length)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.clip(np.asarray(s_ft, float), 0.0, cum[-1])
    return np.stack([np.interp(s, cum, path[:, k]) for k in range(path.shape[1])], axis=1)


def sight_local_goal(ctg: Route, env: Environment, position_ft: NDArray, reach_ft: float,
                     speed_limit: Callable[[float], float], clearance_ft: float,
                     terrain_clearance_ft: float, brake_accel_fps2: float, lag_s: float = 0.0,
                     step_ft: float = 25.0, straight_tolerance_ft: float = 0.0, *,
                     climb: tuple[float, float, float], beyond: bool = False) -> LocalGoal | None:
    """The farthest point of the CTG route (within reach) seen from the vehicle with clearance.

    Along the route, every ``step_ft``, up to the first point whose way from the
    vehicle (as a plan flies it, see ``climb``) is blocked; the speed bound is the table at that distance,
    capped by the speed from which the vehicle can stop there (the route may
    turn beyond it) or, with ``straight_tolerance_ft`` > 0, where the route past
    it first leaves the sight line's extension by more than that
    (:func:`straight_beyond_ft`: a route that only changes height there, as at a
    layer change of the CTG map, needs no stop). ``climb`` = (climb rate ft/s,
    horizontal speed ft/s, vertical lag s): the way checked is the one a plan
    flies (:func:`flown_way_blocked`), not the straight line to the point.

    With ``beyond`` and a goal short of the route's end, the route past the goal is
    searched the same way from the goal, within what is left of the reach, for
    the farthest point in sight of it (``beyond_ft``; :func:`_beyond`): the way
    round a street corner, for a plan that turns there instead of stopping.
    """
    p = np.asarray(position_ft, float)
    path = ctg.path_to_goal(p)
    if len(path) < 2:
        return None
    total = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    s = np.arange(step_ft, min(total, reach_ft) + step_ft, step_ft)
    pts = along(path, np.minimum(s, total))
    tc = _terrain_clearance_ft(env, p, terrain_clearance_ft)
    blocked = flown_way_blocked(env, p, pts, clearance_ft, tc, *climb, first_only=True)
    k = int(np.argmax(blocked)) if blocked.any() else len(pts)
    goal, s_goal = pts[max(k - 1, 0)], float(s[max(k - 1, 0)])
    if k == 0:      # not one step in sight (the route cuts a clearance): the nearer points
        fine_s = np.arange(FINE_STEP_FT, step_ft, FINE_STEP_FT)
        fine = along(path, np.minimum(fine_s, total))
        seen = ~flown_way_blocked(env, p, fine, clearance_ft, tc, *climb, first_only=True)
        j = len(seen) if seen.all() else int(np.argmin(seen))
        if j:
            goal, s_goal = fine[j - 1], float(fine_s[j - 1])
    final = k == len(pts) and s[-1] >= total
    dist = float(np.linalg.norm(goal - p))
    run_on = straight_beyond_ft(path, p, goal, s_goal, straight_tolerance_ft) \
        if straight_tolerance_ft > 0 else 0.0
    bound = min(speed_limit(dist), stopping_speed_fps(dist + run_on, brake_accel_fps2, lag_s)) \
        if not final else speed_limit(dist)
    lg = LocalGoal(goal, bound, dist, np.nan, final, total)       # final: goal is path[-1]
    if not beyond or final:
        return lg
    nxt = _beyond(env, path, goal, s_goal, total, reach_ft - dist, step_ft, clearance_ft, tc, climb)
    if nxt is None:
        return lg
    point, s_next = nxt
    way = dist + float(np.linalg.norm(point[:2] - goal[:2]))
    last = s_next >= total - 1e-6
    run_on = straight_beyond_ft(path, goal, point, s_next, straight_tolerance_ft) \
        if straight_tolerance_ft > 0 and not last else 0.0
    bound = min(speed_limit(way), stopping_speed_fps(way + run_on, brake_accel_fps2, lag_s))
    return replace(lg, beyond_ft=point, beyond_way_ft=way, beyond_final=last,
                   beyond_speed_fps=max(bound, lg.max_speed_fps))


FINE_STEP_FT = 5.0      # the route searched this finely where its first step is out of sight
MIN_BEYOND_FT = 50.0    # a point past the turn nearer than this to the goal is no way round


def _beyond(env: Environment, path: NDArray, goal: NDArray, s_goal_ft: float, total_ft: float,
            reach_ft: float, step_ft: float, clearance_ft: float, terrain_clearance_ft: float,
            climb: tuple[float, float, float]) -> tuple[NDArray, float] | None:
    """The farthest point of ``path`` past arc length ``s_goal_ft`` (within ``reach_ft`` of
    way past the goal) whose way from ``goal`` is clear, and its arc length; None if it
    is nearer than :data:`MIN_BEYOND_FT` to the goal."""
    if reach_ft < MIN_BEYOND_FT:
        return None
    s = np.arange(s_goal_ft + step_ft, min(total_ft, s_goal_ft + reach_ft) + step_ft, step_ft)
    s = np.minimum(s, total_ft)
    pts = along(path, s)
    blocked = flown_way_blocked(env, goal, pts, clearance_ft, terrain_clearance_ft, *climb,
                                first_only=True)
    k = int(np.argmax(blocked)) if blocked.any() else len(pts)
    if k == 0:
        return None
    point = pts[k - 1]
    if np.linalg.norm(point[:2] - goal[:2]) < MIN_BEYOND_FT:
        return None
    return point, float(s[k - 1])


def flown_way_blocked(env: Environment, p: NDArray, pts: NDArray, clearance_ft: float,
                      terrain_clearance_ft: float, climb_fps: float, speed_h_fps: float,
                      lag_s: float, step_ft: float = 5.0, first_only: bool = False,
                      chunk: int = 16) -> NDArray:
    """Per point of ``pts``, whether the way a plan flies there from ``p`` is blocked.

    Not the straight line: the MILP weighs the vertical distance to its goal ten
    times the horizontal (eq. 2.33), so its plan changes height as early as it
    can. A goal below is taken as reached in height at once (the way flown at the
    goal's altitude); a goal above as climbed at ``climb_fps`` at most, after
    the lag, while the plan covers the horizontal distance at ``speed_h_fps``
    (the climb ending above the goal's column, which is free). On rising
    ground a straight line clear by the clearance is not: the plan runs ahead
    of its climb. The ways are sampled at the same fractions, every ``step_ft`` at
    most along the longest. ``first_only``:
    the points are checked ``chunk`` at a time, in order, up to the first
    blocked one; those after it are reported blocked (not checked).
    """
    out = np.zeros(len(pts), bool)
    if not len(pts):
        return out
    # one grid of fractions for every way, from the longest (as the straight check samples)
    n = int(np.ceil(np.linalg.norm(pts[:, :2] - p[:2], axis=1).max() / step_ft)) + 1
    f = np.linspace(0.0, 1.0, max(n, 2))
    size = chunk if first_only else len(pts)
    for lo in range(0, len(pts), size):
        part = slice(lo, lo + size)
        out[part] = _ways_blocked(env, p, pts[part], f, clearance_ft, terrain_clearance_ft,
                                  climb_fps, speed_h_fps, lag_s)
        if first_only and out[part].any():
            out[lo + size:] = True
            break
    return out


def _ways_blocked(env: Environment, p: NDArray, pts: NDArray, f: NDArray, clearance_ft: float,
                  terrain_clearance_ft: float, climb_fps: float, speed_h_fps: float,
                  lag_s: float) -> NDArray:
    d = np.linalg.norm(pts[:, :2] - p[:2], axis=1)
    xy = p[None, None, :2] + (pts[:, None, :2] - p[None, None, :2]) * f[None, :, None]
    dz = (pts[:, 2] - p[2])[:, None]
    t = f[None, :] * d[:, None] / speed_h_fps
    z = np.where(dz > 0, p[2] + np.minimum(dz, climb_fps * np.maximum(t - lag_s, 0.0)),
                 pts[:, None, 2])
    z[:, 0] = p[2]
    hit = env.blocked(np.column_stack([xy.reshape(-1, 2), z.reshape(-1)]), clearance_ft,
                      terrain_clearance_ft)
    return np.asarray(hit.reshape(len(pts), -1).any(axis=1))


def straight_beyond_ft(path: NDArray, p: NDArray, goal: NDArray, s_goal_ft: float,
                       tolerance_ft: float) -> float:
    """How far the route runs on past ``goal`` (at arc length ``s_goal_ft``) within
    ``tolerance_ft`` of the sight line's horizontal extension and ahead of ``goal``, ft
    (sampled every 10 ft)."""
    d = (goal - p)[:2]
    length = float(np.linalg.norm(d))
    if length < 1e-6:
        return 0.0
    d = d / length
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s_goal_ft = min(s_goal_ft, float(cum[-1]))
    s = np.arange(s_goal_ft, cum[-1] + 10.0, 10.0)
    q = along(path, np.minimum(s, cum[-1]))[:, :2] - goal[:2]
    off = np.abs(q @ np.array([-d[1], d[0]]))
    behind = q @ d < -1e-6
    bad = np.flatnonzero((off > tolerance_ft) | behind)
    n = int(bad[0]) if len(bad) else len(s)
    return float(min(s[max(n - 1, 0)], cum[-1]) - s_goal_ft)


def _terrain_clearance_ft(env: Environment, p: NDArray, terrain_clearance_ft: float) -> float:
    """The terrain clearance the free-space checks use at ``p``.

    A vehicle flying lower than the node clearance (thesis city block: 25-33 ft)
    must not see flat ground as an obstacle: terrain counts where it rises above
    what is under the vehicle.
    """
    agl = float(p[2] - env.ground_ft(p[None])[0])
    tc = min(terrain_clearance_ft, agl) if np.isfinite(agl) else terrain_clearance_ft
    return max(tc, 0.0)


def stopping_speed_fps(distance_ft: float, accel_fps2: float, lag_s: float) -> float:
    """The highest speed from which the vehicle stops within ``distance_ft``.

    Braking at ``accel_fps2`` after a command lag of ``lag_s`` (flown at the
    initial speed): v lag + v^2 / (2 a) = d.
    """
    d = max(float(distance_ft), 0.0)
    return float(accel_fps2 * (-lag_s + np.sqrt(lag_s ** 2 + 2.0 * d / accel_fps2)))


def ctg_local_goal(ctg: Route, env: Environment, position_ft: NDArray, reach_ft: float,
                   speed_limit: Callable[[float], float], clearance_ft: float, terrain_clearance_ft: float,
                   min_radius_ft: float = 20.0) -> LocalGoal | None:
    """§2.4.1 on a CTG map; None when the map cannot lead from ``position_ft`` to its goal."""
    p = np.asarray(position_ft, float)
    path = ctg.path_to_goal(p)
    if len(path) < 2:
        return None
    tc = _terrain_clearance_ft(env, p, terrain_clearance_ft)
    disc = float(env.free_disc_radius_ft(p[None], reach_ft, clearance_ft, tc)[0])
    # never less than the distance to the first node: the map's arcs are obstacle-free
    first = float(np.linalg.norm(path[1, :2] - p[:2]))
    radius = min(max(disc, min(first, reach_ft), min_radius_ft), reach_ft)
    goal, final = point_along(path, p, radius)
    # the disc is horizontal, at the vehicle's altitude: a route that climbs or descends
    # past an obstacle's top needs the straight way to the local waypoint checked too
    while radius > min_radius_ft and env.segment_blocked(p[None], goal[None], clearance_ft, 0.0)[0]:
        radius *= 0.7
        goal, final = point_along(path, p, radius)
    dist = float(np.linalg.norm(goal - p))
    remaining = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return LocalGoal(goal, speed_limit(dist), dist, disc, final, remaining)


def straight_local_goal(position_ft: NDArray, target_ft: NDArray,
                        speed_limit: Callable[[float], float]) -> LocalGoal:
    """Types 0 and 3: the waypoint itself, obstacles ignored (thesis §4.3.2)."""
    dist = float(np.linalg.norm(np.asarray(target_ft) - position_ft))
    return LocalGoal(np.asarray(target_ft, float), speed_limit(dist), dist, np.inf, True, dist)


def contour_local_goal(position_ft: NDArray, target_ne_ft: NDArray, lookahead_ft: float
                       ) -> tuple[NDArray, bool]:
    """Types 4 and 5: (north, east) at most ``lookahead_ft`` ahead on the line, and final?"""
    p = np.asarray(position_ft, float)[:2]
    d = np.asarray(target_ne_ft, float) - p
    dist = float(np.linalg.norm(d))
    if dist <= lookahead_ft:
        return np.asarray(target_ne_ft, float), True
    return p + d * (lookahead_ft / dist), False


def approach_speed_fps(remaining_ft: float, brake_accel_fps2: float,
                       speed_limit: Callable[[float], float]) -> float:
    """Speed from which a vehicle can still stop in ``remaining_ft``: min(table, sqrt(2 a d))."""
    d = max(float(remaining_ft), 0.0)
    return min(speed_limit(d), float(np.sqrt(2.0 * brake_accel_fps2 * d)) + 1.0)
