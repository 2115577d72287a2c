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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import BigM, _projections, add_arrival, add_indicator_rows, polygon, polygon_norm
from .formulation import Formulation, Settings, add_vehicle, finish_build, start_build
from .lp import INF, ModelBuilder
from .warm_start import arrival_bins, complete_vehicle, put_block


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
    goals = np.atleast_2d(np.asarray(p.goals_ft, float))
    n_goals, h, c, k = len(goals), s.horizon, s.polygon_sides, s.big_m
    b = start_build(s)
    mb, big_m = b.mb, b.big_m
    vmax = p.vehicle.max_speed_h_fps if p.max_speed_h_fps is None else p.max_speed_h_fps
    v = add_vehicle(mb, p.vehicle, np.asarray(p.state0, float), vmax, s, big_m)
    pn, pe, pu = v.state[:, 0], v.state[:, 1], v.state[:, 2]
    tbs = [mb.binary(timebin_name(i), h + 1) for i in range(n_goals)]
    nonarr = mb.binary("nonarr", n_goals)
    xyerr = mb.var("XYerr", (), 0.0)                                            # eq. (3.14)
    zerr = mb.var("Zerr", (), 0.0)                                              # eq. (3.17)
    for i, (g, tb) in enumerate(zip(goals, tbs)):
        add_arrival(mb, f"arrive{i + 1}", pn, pe, pu, g, tb, c, big_m, p.margin_h_ft,
                    p.margin_z_ft, eqs="first" if i == 0 else "second")          # eqs. 3.1-3.6
        m1 = 1.0 if s.fast else k
        mb.rows(f"nonarr{i + 1}-none", np.append(tb, nonarr[i])[None, :],
                np.append(np.full(h + 1, m1), 1.0)[None, :], 1.0, INF,
                eq="3.7" if i == 0 else "3.9")                                  # eq. (3.7), eq. (3.9)
        # nonarr_i <= M (1 - TimeBin_i[t]): reached at some step -> not "not reached"
        add_indicator_rows(mb, f"nonarr{i + 1}-some", np.full((h + 1, 1), nonarr[i]),
                           np.ones((h + 1, 1)), 0.0, big_m, on=(tb,), m=m1,
                           eq="3.8" if i == 0 else "3.10")                      # eq. (3.8), eq. (3.10)
    for i in range(n_goals - 1):
        _add_order(mb, f"order{i + 1}", tbs[i], tbs[i + 1], h, s.fast)          # eq. (3.11)
    _add_end_distance(mb, v.state[h], goals, nonarr, xyerr, zerr, c, big_m)      # eqs. 3.13-3.20
    if n_goals > 1:
        mb.minimize(nonarr[:-1], k)                                              # eq. (3.21)
    mb.minimize(xyerr, 1.0)                                                      # eq. (3.21)
    mb.minimize(zerr, 10.0)
    return finish_build(b, "multi_waypoint", tbs[-1], p.vehicle, p.state0)


def complete_multi_waypoint(p: MultiWaypoint, s: Settings, f: Formulation, inputs: NDArray
                            ) -> NDArray:
    """A full, feasible assignment of ``f``'s variables for the given inputs (a warm start):
    the states simulated, each waypoint's arrival at the first step at it after the one
    before it was reached (the order, eq. 3.11), nonarr where it is not reached, and the
    end-of-horizon distance to the first one not reached; as ``complete_single_goal``."""
    m = f.model
    x, states, _ = complete_vehicle(p.vehicle, s, f, p.state0, inputs, p.max_speed_h_fps)
    goals = np.atleast_2d(np.asarray(p.goals_ft, float))
    nonarr = np.zeros(len(goals))
    first, pending = 0, None
    for i, g in enumerate(goals):
        d_h = polygon_norm(g[0] - states[:, 0], g[1] - states[:, 1], s.polygon_sides)
        at = (d_h <= p.margin_h_ft + 1e-6) & (np.abs(g[2] - states[:, 2]) <= p.margin_z_ft + 1e-6)
        at[:first] = False
        tb = arrival_bins(at & (pending is None), False)
        if tb.any():
            first = int(np.argmax(tb))
        else:
            nonarr[i] = 1.0
            pending = i if pending is None else pending
        put_block(m, x, timebin_name(i), tb)
    put_block(m, x, "nonarr", nonarr)
    last = states[-1]
    if pending is None:
        put_block(m, x, "XYerr", np.array(0.0))
        put_block(m, x, "Zerr", np.array(0.0))
    else:
        g = goals[pending]
        xy = polygon_norm(np.array([g[0] - last[0]]), np.array([g[1] - last[1]]), s.polygon_sides)
        put_block(m, x, "XYerr", np.maximum(xy, 0.0).reshape(()))
        put_block(m, x, "Zerr", np.array(abs(g[2] - last[2])))
    return x


def _add_order(mb: ModelBuilder, name: str, first: NDArray, second: NDArray, h: int,
               fast: bool) -> None:
    """Waypoint ``second`` is not reached before ``first`` (eq. 3.11)."""
    if not fast:
        w = 2.0 ** (h + 1 - np.arange(h + 1))
        mb.rows(name, np.concatenate([second, first])[None, :],
                np.concatenate([w, -w])[None, :], -INF, 0.0, eq="3.11")         # eq. (3.11)
        return
    tri = np.tril(np.ones((h + 1, h + 1)))
    cols = np.concatenate([np.broadcast_to(second, (h + 1, h + 1)),
                           np.broadcast_to(first, (h + 1, h + 1))], axis=1)
    mb.rows(name, cols, np.concatenate([tri, -tri], axis=1), -INF, 0.0, eq="3.11")


def _add_end_distance(mb: ModelBuilder, last: NDArray, goals: NDArray, nonarr: NDArray,
                      xyerr: NDArray, zerr: NDArray, c: int, big_m: BigM) -> None:
    """XYerr, Zerr = distance at H to the first waypoint not reached.

    Waypoint 1: eq. (3.13), eq. (3.15), eq. (3.16) (relaxed unless nonarr_1);
    waypoint i > 1: eq. (3.18), eq. (3.19), eq. (3.20) (relaxed unless nonarr_i and
    every earlier one reached).
    """
    cols, coefs = _projections(np.array([last[0]]), np.array([last[1]]), c)
    s, co = polygon(c)
    for i, g in enumerate(goals):
        gd = g[0] * s + g[1] * co
        on, off = (np.full(c, nonarr[i]),), tuple(np.full(c, j) for j in nonarr[:i])
        # -p.dir - XYerr <= -g.dir + M (1 - nonarr_i) + M sum_{j<i} nonarr_j
        rc = np.hstack([cols, np.full((c, 1), xyerr)])
        rk = np.hstack([-coefs, -np.ones((c, 1))])
        m = big_m.upper(cols, -coefs, -gd)
        add_indicator_rows(mb, f"enddist{i + 1}-h", rc, rk, -gd, big_m, on=on, off=off, m=m,
                           eq="3.13" if i == 0 else "3.18")                    # eq. (3.13), eq. (3.18)
        for side, sign, eq in (("upper", -1.0, ("3.15", "3.19")), ("lower", 1.0, ("3.16", "3.20"))):
            mz = big_m.upper(np.array([[last[2]]]), np.array([[sign]]), sign * g[2])
            add_indicator_rows(mb, f"enddist{i + 1}-z-{side}", np.array([[last[2], zerr]]),
                               np.array([[sign, -1.0]]), sign * g[2], big_m,
                               on=(nonarr[i:i + 1],), off=tuple(nonarr[j:j + 1] for j in range(i)),
                               m=mz, eq=eq[0] if i == 0 else eq[1])   # eq. (3.15), eq. (3.16), eq. (3.19), eq. (3.20)
