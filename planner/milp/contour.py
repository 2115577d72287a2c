"""Contour flight, thesis §3.2.2, eqs. 3.30-3.47, in the vertical plane toward the goal.

The state is (w, z, vw, vz, aw, az): distance along the track and altitude.
The reference is the fitted terrain model plus the contour height h.

minimize   sum_t K (H + 1 - t) (1 - TimeBin[t]) + sum_t werr[t]
         + c1 sum_t zminus[t] + c2 sum_t zplus[t]
         + soft-limit penalties + 0.001 sum |input|                    eq. (3.47)
subject to the vehicle blocks on two axes, arrival (3.30)-(3.33), horizontal
distance (3.34)-(3.35), segment location (3.36)-(3.40) and the altitude
excess / shortage against the model within the margins (3.41)-(3.46).

Beyond the thesis: ``center_weight`` (default 0, the thesis) adds
center_weight sum_t |z[t] - r(w_t)|, the distance from the commanded height
inside the band. Without it nothing in eq. 3.47 prefers the middle of the band
and a plan climbs no more than it must, so the vehicle rides the band's edge
(the lower one on climbs). The reference height r(w_t) is taken at the
distance w_t the vehicle would reach at its start speed (no location binaries:
the pull is soft and the band itself keeps the exact segment logic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import BigM, add_arrival, add_indicator_rows, add_stay
from .formulation import Formulation, Settings, add_vehicle, finish_build, start_build
from .lp import INF, ModelBuilder
from .warm_start import arrival_bins, complete_vehicle, put_block


@dataclass(frozen=True)
class Contour:
    vehicle: VehicleModel          # a two-axis model (w, z)
    state0: NDArray                # (6,)
    goal_wz: NDArray               # (2,) goal position in the plane
    w_ft: NDArray                  # (npt,) terrain model abscissae
    z_ft: NDArray                  # (npt,) terrain model heights (fitted)
    height_ft: float               # h above the modelled terrain
    margin_plus_ft: float
    margin_minus_ft: float
    c1: float | None = None        # weight of altitude shortage (default K H)
    c2: float | None = None        # weight of altitude excess (default K H)
    max_speed_h_fps: float | None = None
    margin_w_ft: float = 0.0       # arrival margins (0: exactly at the goal, as written)
    margin_z_ft: float = 0.0
    stay: bool = False             # hover waypoint: arrive and stay (eq. 1.19)
    center_weight: float = 0.0     # per ft from the commanded height, per step (0: thesis)


def build_contour(p: Contour, s: Settings = Settings()) -> Formulation:
    if p.vehicle.axes != 2:
        raise ValueError("contour flight needs the two-axis (w, z) vehicle model")
    h, k = s.horizon, s.big_m
    b = start_build(s)
    mb, big_m = b.mb, b.big_m
    vmax = p.vehicle.max_speed_h_fps if p.max_speed_h_fps is None else p.max_speed_h_fps
    v = add_vehicle(mb, p.vehicle, np.asarray(p.state0, float), vmax, s, big_m)
    w, z = v.state[:, 0], v.state[:, 1]
    gw, gz = float(p.goal_wz[0]), float(p.goal_wz[1])
    timebin = mb.binary("TimeBin", h + 1)
    add_arrival(mb, "arrive", w, None, z, np.array([gw, 0.0, gz]), timebin, s.polygon_sides,
                big_m, p.margin_w_ft, p.margin_z_ft, once=not p.stay, eqs="contour")  # eqs. 3.30-3.33
    if p.stay:
        add_stay(mb, "stay", timebin)                                            # eq. (1.19)
    werr = mb.var("werr", h + 1, 0.0)
    mb.rows("werr-upper", np.stack([w, werr], 1), [1.0, -1.0], -INF, gw, eq="3.34")    # eq. (3.34)
    mb.rows("werr-lower", np.stack([w, werr], 1), [-1.0, -1.0], -INF, -gw, eq="3.35")  # eq. (3.35)
    zplus = mb.var("zplus", h + 1, 0.0)
    zminus = mb.var("zminus", h + 1, 0.0)
    if big_m.k is None:     # fast build: the same reference, located without big-M
        _add_segments_incremental(mb, p, w, z, zplus, zminus, h)
    else:
        _add_segments(mb, p, w, z, zplus, zminus, big_m, h)                      # eqs. 3.36-3.46
    mb.minimize(werr, 1.0)                                                       # eq. (3.47)
    mb.minimize(zminus, k * h if p.c1 is None else p.c1)
    mb.minimize(zplus, k * h if p.c2 is None else p.c2)
    if p.center_weight > 0:
        _add_center(mb, p, z, h)
    return finish_build(b, "contour", timebin, p.vehicle, p.state0)


def complete_contour(p: Contour, s: Settings, f: Formulation, inputs: NDArray) -> NDArray:
    """A full, feasible assignment of ``f``'s variables for the given (w, z) inputs (a warm
    start): the states simulated, the piece each step lies over, excess and shortage
    against it, the arrival binaries; as ``complete_single_goal`` for the single goal."""
    m = f.model
    x, states, _ = complete_vehicle(p.vehicle, s, f, p.state0, inputs, p.max_speed_h_fps)
    w, z = states[:, 0], states[:, 1]
    gw, gz = float(p.goal_wz[0]), float(p.goal_wz[1])
    put_block(m, x, "werr", np.abs(w - gw))
    wi, zi = np.asarray(p.w_ft, float), np.asarray(p.z_ft, float) + p.height_ft
    if "wBin" in m.var_blocks:                           # as written: the piece's binary
        piece = np.searchsorted(wi, w, side="right")    # 0 before, npt after, i + 1 on i
        wbin = np.zeros((len(w), len(wi) + 1))
        wbin[np.arange(len(w)), piece] = 1.0
        put_block(m, x, "wBin", wbin)
    else:                                                # fast: how far into each piece
        col = m.indices("state")[:, 0]
        knots, _ = reference_knots(p, float(m.lb[col].min()), float(m.ub[col].max()))
        put_block(m, x, "wDelta", np.clip(w[:, None] - knots[None, :-1], 0.0, np.diff(knots)))
        if "wInc" in m.var_blocks:
            put_block(m, x, "wInc", (w[:, None] >= knots[None, 1:-1]).astype(float))
    ref = np.interp(w, wi, zi)                           # flat beyond the ends, as the rows
    put_block(m, x, "zplus", np.maximum(z - ref - p.margin_plus_ft, 0.0))
    put_block(m, x, "zminus", np.maximum(ref - z - p.margin_minus_ft, 0.0))
    if "zdev" in m.var_blocks:
        put_block(m, x, "zdev", np.abs(z - center_reference(p, len(w) - 1)))
    at = (np.abs(w - gw) <= p.margin_w_ft + 1e-6) & (np.abs(z - gz) <= p.margin_z_ft + 1e-6)
    put_block(m, x, "TimeBin", arrival_bins(at, p.stay))
    return x


def center_reference(p: Contour, h: int) -> NDArray:
    """(h + 1,) the commanded height r(w_t) at the distance the start speed reaches."""
    w_pred = np.clip(float(p.state0[0]) + max(float(p.state0[2]), 0.0) * p.vehicle.dt_s
                     * np.arange(h + 1), None, float(p.goal_wz[0]))
    return np.interp(w_pred, p.w_ft, p.z_ft) + p.height_ft


def _add_center(mb: ModelBuilder, p: Contour, z: NDArray, h: int) -> None:
    """zdev[t] >= |z[t] - r(w_t)|, w_t at the start speed, with weight center_weight."""
    ref = center_reference(p, h)
    zdev = mb.var("zdev", h + 1, 0.0)
    mb.rows("center-upper", np.stack([z, zdev], 1), [1.0, -1.0], -INF, ref)
    mb.rows("center-lower", np.stack([z, zdev], 1), [-1.0, -1.0], -INF, -ref)
    mb.minimize(zdev[1:], p.center_weight)


def reference_knots(p: Contour, w_lo: float, w_hi: float) -> tuple[NDArray, NDArray]:
    """Abscissae and heights of the reference r(w) (fitted terrain + h) over [w_lo, w_hi]:
    the model's points, flat beyond the first and the last one, zero-length pieces dropped."""
    wi, zi = np.asarray(p.w_ft, float), np.asarray(p.z_ft, float) + p.height_ft
    knots = np.concatenate([[min(w_lo, wi[0])], wi, [max(w_hi, wi[-1])]])
    heights = np.concatenate([[zi[0]], zi, [zi[-1]]])
    keep = np.concatenate([[True], np.diff(knots) > 1e-9])
    return knots[keep], heights[keep]


def _add_segments_incremental(mb: ModelBuilder, p: Contour, w: NDArray, z: NDArray,
                              zplus: NDArray, zminus: NDArray, h: int) -> None:
    """Excess and shortage against r(w_t) by the incremental method (the fast build).

    The reference is the same piecewise-linear function as in eqs. 3.36-3.46
    (flat before the first point and after the last); instead of one location
    binary per piece with big-M rows on z, w_t = w_0 + sum_i d[t, i] with
    d[t, i] in [0, L_i], piece i + 1 started only once piece i is full
    (wInc[t, i] = 1), and r(w_t) = r_0 + sum_i slope_i d[t, i] enters the excess
    and shortage rows directly. The two model the same set of (w, z, zplus,
    zminus), so the optimum is the thesis's; the LP relaxation of this one is
    the tighter (the incremental method is locally ideal), which is what makes it
    fast. Pieces a step cannot reach are fixed (full or empty) from the bounds.
    """
    lb, ub = mb.bounds()
    knots, heights = reference_knots(p, float(lb[w].min()), float(ub[w].max()))
    length = np.diff(knots)
    slope = np.diff(heights) / length
    n = len(length)
    w_lo, w_hi = lb[w][:, None], ub[w][:, None]
    d_lo = np.clip(w_lo - knots[None, :-1], 0.0, length[None, :])
    d_hi = np.clip(w_hi - knots[None, :-1], 0.0, length[None, :])
    d = mb.var("wDelta", (h + 1, n), d_lo, d_hi)
    ones = np.ones((h + 1, 1))
    mb.rows("w-pieces", np.concatenate([w[:, None], d], 1),
            np.concatenate([ones, -np.ones((h + 1, n))], 1), knots[0], knots[0],
            eq="3.40")                                       # eq. (3.40): one place on r(w)
    if n > 1:
        full_lo = (w_lo > knots[None, 1:-1] + 1e-9).astype(float)  # past the boundary: full
        full_hi = (w_hi >= knots[None, 1:-1] - 1e-9).astype(float)  # short of it: empty
        y = mb.var("wInc", (h + 1, n - 1), full_lo, full_hi, integer=True)
        mb.rows("w-piece-full", np.stack([d[:, :-1], y], 2).reshape(-1, 2),
                np.stack([np.ones((h + 1, n - 1)), -np.broadcast_to(length[:-1], (h + 1, n - 1))],
                         2).reshape(-1, 2), 0.0)
        mb.rows("w-piece-next", np.stack([d[:, 1:], y], 2).reshape(-1, 2),
                np.stack([np.ones((h + 1, n - 1)), -np.broadcast_to(length[1:], (h + 1, n - 1))],
                         2).reshape(-1, 2), -INF, 0.0)
    # z - r(w) - zplus <= margin_plus and r(w) - z - zminus <= margin_minus
    cols_p = np.concatenate([z[:, None], d, zplus[:, None]], 1)
    coefs_p = np.concatenate([ones, -np.broadcast_to(slope, (h + 1, n)), -ones], 1)
    mb.rows("excess", cols_p, coefs_p, -INF, p.margin_plus_ft + heights[0], eq="3.43")  # eq. (3.43)
    cols_m = np.concatenate([z[:, None], d, zminus[:, None]], 1)
    coefs_m = np.concatenate([-ones, np.broadcast_to(slope, (h + 1, n)), -ones], 1)
    mb.rows("shortage", cols_m, coefs_m, -INF, p.margin_minus_ft - heights[0], eq="3.44")  # eq. (3.44)


def _add_segments(mb: ModelBuilder, p: Contour, w: NDArray, z: NDArray, zplus: NDArray,
                  zminus: NDArray, big_m: BigM, h: int) -> None:
    """wBin[t, i]: which piece of the reference the vehicle is over; excess and shortage."""
    wi, zi = np.asarray(p.w_ft, float), np.asarray(p.z_ft, float) + p.height_ft
    npt = len(wi)
    alpha = np.diff(zi) / np.diff(wi)
    wbin = mb.binary("wBin", (h + 1, npt + 1))
    mb.rows("wbin-one", wbin, 1.0, 1.0, 1.0, eq="3.40")                          # eq. (3.40)
    if big_m.k is None:     # fast: a piece the vehicle cannot be over at step t is excluded
        lb, ub = mb.bounds()
        w_lo, w_hi = lb[w][:, None], ub[w][:, None]
        left = np.concatenate([[-np.inf], wi])[None, :]
        right = np.concatenate([wi, [np.inf]])[None, :]
        mb.tighten_upper(wbin, np.where((w_hi < left) | (w_lo > right), 0.0, 1.0))
    ones = np.ones(h + 1)

    def located(name: str, i: int, sign: float, bound: float, eq: str) -> None:
        # sign * w <= sign * bound + M (1 - wBin[t, i])
        add_indicator_rows(mb, name, w[:, None], np.full((h + 1, 1), sign), sign * bound, big_m,
                           on=(wbin[:, i],), eq=eq)

    located("w-before", 0, 1.0, wi[0], "3.36")                                   # eq. (3.36)
    for i in range(npt - 1):
        located(f"w-seg{i + 1}-after", i + 1, -1.0, wi[i], "3.37")              # eq. (3.37)
        located(f"w-seg{i + 1}-before", i + 1, 1.0, wi[i + 1], "3.38")          # eq. (3.38)
    located("w-after", npt, -1.0, wi[-1], "3.39")                                # eq. (3.39)
    # reference on piece i: r(w) = a_i w + b_i (flat before the first and after the last point)
    slopes = np.concatenate([[0.0], alpha, [0.0]])
    offsets = np.concatenate([[zi[0]], zi[:-1] - alpha * wi[:-1], [zi[-1]]])
    last = len(slopes) - 1
    for i, (a, b) in enumerate(zip(slopes, offsets)):
        # eq. (3.41), eq. (3.42) before the first point; eq. (3.43), eq. (3.44) over a
        # segment; eq. (3.45), eq. (3.46) after the last point
        eqs = ("3.41", "3.42") if i == 0 else ("3.45", "3.46") if i == last else ("3.43", "3.44")
        for name, sign, err, margin, eq in (("excess", 1.0, zplus, p.margin_plus_ft, eqs[0]),
                                            ("shortage", -1.0, zminus, p.margin_minus_ft, eqs[1])):
            # sign (z - a w - b) - err <= margin + M (1 - wBin[t, i])
            cols = np.stack([z, w, err], 1)
            coefs = np.stack([sign * ones, -sign * a * ones, -ones], 1)
            m = big_m.upper(cols[:, :2], coefs[:, :2], margin + sign * b)
            add_indicator_rows(mb, f"{name}-seg{i}", cols, coefs, margin + sign * b, big_m,
                               on=(wbin[:, i],), m=m, eq=eq)
