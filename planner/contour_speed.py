"""The contour legs' speed bound: how fast the vehicle may fly now and still follow
the contour band over the climbs and descents ahead (beyond the thesis, whose
§2.4.1 table alone lets it meet a valley or a ridge of a real DEM faster than it can
follow it; docs/deviations.md)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..terrain.world import World
from .vehicle import NE, VU, U, VehicleModel, vehicle_lag_s


def climb_bound_fps(world: World, xp: NDArray, target: NDArray, height: float,
                     vehicle: VehicleModel, climbs_only: bool = False) -> float:
    """Contour: the speed at which the climb or descent ahead can still be flown.

    Every point at distance s ahead on the line (up to contour_slope_lookahead_ft)
    must be reached inside the band (:func:`_band_times_s`: the earliest time it can,
    from the altitude and vertical speed now, through the bands before it; plus
    the command lag), so the horizontal speed now is at most the speed from which,
    braking at ``contour.brake_accel_fps2`` (with the wind's push along and
    across the line: :meth:`.VehicleModel.braking_fps2`), the vehicle gets there no
    sooner (:func:`latest_speed_fps`; s / that time with no braking). The thesis's
    table alone lets the vehicle meet a valley or a ridge of the real DEM faster
    than it can follow it. ``climbs_only``: the lower edge alone (the climbs).
    """
    cp = world.mission.params.contour
    d = target[NE] - xp[NE]

    span = min(float(np.linalg.norm(d)), cp.slope_lookahead_ft)
    if span < cp.sample_ft:
        return np.inf
    s = np.arange(cp.sample_ft, span + 1e-9, cp.sample_ft)
    pts = xp[NE] + np.outer(s, d / np.linalg.norm(d))
    ground = world.terrain.height_ft(pts[:, 0], pts[:, 1], strict=False)
    if not np.isfinite(ground).all():
        s, ground = s[np.isfinite(ground)], ground[np.isfinite(ground)]
    use = cp.margin_use
    lo = ground + height - use * cp.margin_minus_ft
    hi = ground + height + use * cp.margin_plus_ft
    if climbs_only:             # the band's lower edge alone: being above it is safe
        hi = np.full_like(hi, np.inf)
    t_need = _band_times_s(lo, hi, float(xp[U]), float(xp[VU]), vehicle)
    ok = t_need > 0
    if not ok.any():
        return np.inf
    t_need = t_need[ok] + vehicle_lag_s(vehicle)
    brake = vehicle.braking_fps2(cp.brake_accel_fps2, d / np.linalg.norm(d))
    return max(float(np.min(latest_speed_fps(s[ok], t_need, brake))), cp.min_speed_fps)


def latest_speed_fps(s_ft: NDArray, t_s: NDArray, brake_fps2: float) -> NDArray:
    """The highest speed now from which a vehicle that brakes at ``brake_fps2`` reaches the
    point ``s_ft`` ahead no sooner than ``t_s``: s / t + a t / 2 while it is still moving
    there (t <= sqrt(2 s / a)), else sqrt(2 a s) (it can stop short and wait). With no
    braking (0), the speed held all the way: s / t."""
    s, t = np.asarray(s_ft, float), np.asarray(t_s, float)
    if brake_fps2 <= 0:
        return s / t
    a = brake_fps2
    return np.where(t <= np.sqrt(2 * s / a), s / t + a * t / 2, np.sqrt(2 * a * s))


CLIMB_RESERVE = 0.9
"""The contour speed bound plans the climbs and descents ahead at this share of the
vertical speed limits: at the full limits it leaves no slack for the command lag and
the terrain fit (Jacksboro's W3 left its band on 0.8 % of its samples, up to 5.4 ft,
in and out of a narrow valley); at 0.9 on none."""


def _band_times_s(lo: NDArray, hi: NDArray, z0: float, vz0: float,
                  vehicle: VehicleModel) -> NDArray:
    """The earliest time the altitude can be inside each band [lo_j, hi_j] ahead, the
    bands before it passed in order: from now (altitude z0, vertical speed vz0) at the
    vertical speed and acceleration limits, or from an earlier band at the vertical
    speed limit, plus the time to turn the vertical speed round where the way turns
    from a descent to a climb or back. Longest path over the bands, in order."""
    up = CLIMB_RESERVE * vehicle.max_speed_z_fps
    down = -CLIMB_RESERVE * vehicle.min_speed_z_fps
    acc_up, acc_down = vehicle.max_accel_z_fps2, -vehicle.min_accel_z_fps2
    climb0 = lo - z0                    # > 0: band j above the vehicle
    drop0 = z0 - hi                     # > 0: below it
    t = np.where(climb0 > 0, vertical_change_s(climb0.clip(0), np.full_like(lo, vz0), up, acc_up),
                 np.where(drop0 > 0, vertical_change_s(drop0.clip(0), np.full_like(lo, -vz0), down,
                                                       acc_down), 0.0))
    way = np.sign(climb0.clip(0) - drop0.clip(0))      # the way band j is reached from now
    for j in range(1, len(lo)):
        rise = (lo[j] - hi[:j]).clip(0) / up
        fall = (lo[:j] - hi[j]).clip(0) / down
        step = np.maximum(rise, fall)
        turn = np.where(rise > 0, way[:j] < 0, np.where(fall > 0, way[:j] > 0, False))
        via = t[:j] + step + turn * np.where(rise > 0, up / acc_up, down / acc_down)
        k = int(np.argmax(np.where(step > 0, via, -np.inf)))
        if step[k] > 0 and via[k] > t[j]:
            t[j] = via[k]
            way[j] = 1.0 if rise[k] > 0 else -1.0
    return t


def vertical_change_s(need_ft: NDArray, v0_fps: NDArray, vmax_fps: NDArray | float,
                      accel_fps2: NDArray | float) -> NDArray:
    """Least time to move ``need_ft`` (>= 0) along one axis from speed ``v0_fps`` (signed,
    positive toward the need) with |v| <= vmax and |a| <= accel, any end speed: stop first
    if moving away, then speed up to vmax (or as far as the way allows) and hold it."""
    v0 = np.minimum(np.asarray(v0_fps, float), vmax_fps)
    back = np.maximum(-v0, 0.0)
    t_stop = back / accel_fps2
    d = np.asarray(need_ft, float) + back * back / (2 * accel_fps2)  # the way back, to cover
    v = np.maximum(v0, 0.0)
    d_full = (vmax_fps * vmax_fps - v * v) / (2 * accel_fps2)         # reaching vmax
    t_full = (vmax_fps - v) / accel_fps2 + np.maximum(d - d_full, 0.0) / vmax_fps
    t_part = (np.sqrt(v * v + 2 * accel_fps2 * d) - v) / accel_fps2
    return t_stop + np.where(d >= d_full, t_full, t_part)
