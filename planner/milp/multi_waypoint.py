"""Multiple waypoints, thesis §3.1, eqs. 3.1-3.21, generalized to n waypoints in order.

minimize   sum_t K (H + 1 - t) (1 - TimeBin_n[t])      reach the last one as fast as possible
         + K sum_{i<n} nonarr_i                          every earlier one reached  eq. (3.21)
         + XYerr + 10 Zerr                                end-of-horizon distance to the
                                                          first waypoint not reached
         + soft-limit penalties + 0.001 sum |input|       as eq. (2.33)
subject to the vehicle blocks (eqs. 2.1-2.23), arrival binaries per waypoint
(eqs. 3.1-3.6), non-arrival binaries (3.7-3.10), order (3.11) and the
end-of-horizon distances (3.13-3.20).

The order constraint is eq. 3.11 as written (weights 2^(H+1-t)); the fast
build uses the equivalent cumulative form "waypoint i+1 cannot have been
reached by step t unless waypoint i has", which has the same integer points
and a tighter relaxation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import BigM, _projections, add_arrival, polygon
from .formulation import Formulation, Settings, add_vehicle, arrival_weights, scaled
from .lp import INF, ModelBuilder


@dataclass(frozen=True)
class MultiWaypoint:
    vehicle: VehicleModel
    state0: NDArray
    goals_ft: NDArray                 # (n, 3), in the order to fly them
    max_speed_h_fps: float | None = None
    margin_h_ft: float = 0.0
    margin_z_ft: float = 0.0


def timebin_name(i: int) -> str:
    return f"TimeBin{i + 1}"


def build_multi_waypoint(p: MultiWaypoint, s: Settings = Settings()) -> Formulation:
    t0 = time.perf_counter()
    goals = np.atleast_2d(np.asarray(p.goals_ft, float))
    n_goals, h, c, k = len(goals), s.horizon, s.polygon_sides, s.big_m
    mb = ModelBuilder()
    big_m = BigM(mb, None if s.derived_big_m else k)
    vmax = p.vehicle.max_speed_h_fps if p.max_speed_h_fps is None else p.max_speed_h_fps
    v = add_vehicle(mb, p.vehicle, np.asarray(p.state0, float), vmax, s, big_m)
    pn, pe, pu = v.state[:, 0], v.state[:, 1], v.state[:, 2]
    tbs = [mb.binary(timebin_name(i), h + 1) for i in range(n_goals)]
    nonarr = mb.binary("nonarr", n_goals)
    xyerr = mb.var("XYerr", (), 0.0)
    zerr = mb.var("Zerr", (), 0.0)
    for i, (g, tb) in enumerate(zip(goals, tbs)):
        add_arrival(mb, f"arrive{i + 1}", pn, pe, pu, g, tb, c, big_m,
                    p.margin_h_ft, p.margin_z_ft)                                # (3.1)-(3.6)
        m1 = 1.0 if s.fast else k
        mb.rows(f"nonarr{i + 1}-none", np.append(tb, nonarr[i])[None, :],
                np.append(np.full(h + 1, m1), 1.0)[None, :], 1.0, INF)          # eq. (3.7)
        mb.rows(f"nonarr{i + 1}-some", np.stack([np.full(h + 1, nonarr[i]), tb], 1),
                [1.0, m1], -INF, m1)                                             # eq. (3.8)
    for i in range(n_goals - 1):
        _add_order(mb, f"order{i + 1}", tbs[i], tbs[i + 1], h, s.fast)          # eq. (3.11)
    _add_end_distance(mb, v.state[h], goals, nonarr, xyerr, zerr, c, big_m, k)   # (3.13)-(3.20)
    w = arrival_weights(h, k)
    mb.offset += float(w.sum())
    mb.minimize(tbs[-1], -w)                                                     # eq. (3.21)
    if n_goals > 1:
        mb.minimize(nonarr[:-1], k)
    mb.minimize(xyerr, 1.0)
    mb.minimize(zerr, 10.0)
    scale = 1.0 / k if s.fast else 1.0
    return Formulation("multi_waypoint", scaled(mb, scale), scale, h, s.fast,
                       time.perf_counter() - t0,
                       p.vehicle, np.asarray(p.state0, float))


def _add_order(mb: ModelBuilder, name: str, first: NDArray, second: NDArray, h: int,
               fast: bool) -> None:
    """Waypoint ``second`` is not reached before ``first`` (eq. 3.11)."""
    if not fast:
        w = 2.0 ** (h + 1 - np.arange(h + 1))
        mb.rows(name, np.concatenate([second, first])[None, :],
                np.concatenate([w, -w])[None, :], -INF, 0.0)                    # eq. (3.11)
        return
    tri = np.tril(np.ones((h + 1, h + 1)))
    cols = np.concatenate([np.broadcast_to(second, (h + 1, h + 1)),
                           np.broadcast_to(first, (h + 1, h + 1))], axis=1)
    mb.rows(name, cols, np.concatenate([tri, -tri], axis=1), -INF, 0.0)


def _add_end_distance(mb: ModelBuilder, last: NDArray, goals: NDArray, nonarr: NDArray,
                      xyerr: NDArray, zerr: NDArray, c: int, big_m: BigM, k: float) -> None:
    """Eqs. (3.13)-(3.20): XYerr, Zerr = distance at H to the first waypoint not reached."""
    cols, coefs = _projections(np.array([last[0]]), np.array([last[1]]), c)
    s, co = polygon(c)
    for i, g in enumerate(goals):
        gd = g[0] * s + g[1] * co
        relax = [nonarr[i]] + list(nonarr[:i])        # K (1 - nonarr_i) + K sum_{j<i} nonarr_j
        # -p.dir - XYerr + M nonarr_i - M sum_{j<i} nonarr_j <= -g.dir + M
        m = big_m.upper(cols, -coefs, -gd)
        rc = np.hstack([cols, np.full((c, 1), xyerr), np.tile(relax, (c, 1))])
        rk = np.hstack([-coefs, -np.ones((c, 1)), m[:, None], -np.repeat(m[:, None], i, 1)])
        mb.rows(f"enddist{i + 1}-h", rc, rk, -INF, -gd + m)                     # (3.13), (3.18)
        for side, sign in (("upper", -1.0), ("lower", 1.0)):
            mz = big_m.upper(np.array([[last[2]]]), np.array([[sign]]), sign * g[2])
            rcz = np.array([[last[2], zerr] + relax])
            rkz = np.array([[sign, -1.0, mz[0]] + [-mz[0]] * i])
            mb.rows(f"enddist{i + 1}-z-{side}", rcz, rkz, -INF, sign * g[2] + mz[0])  # (3.15)-(3.20)
