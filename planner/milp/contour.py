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

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import BigM, add_stay
from .formulation import Formulation, Settings, add_vehicle, arrival_weights, scaled
from .lp import INF, ModelBuilder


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
    t0 = time.perf_counter()
    if p.vehicle.axes != 2:
        raise ValueError("contour flight needs the two-axis (w, z) vehicle model")
    h, k = s.horizon, s.big_m
    mb = ModelBuilder()
    big_m = BigM(mb, None if s.derived_big_m else k)
    vmax = p.vehicle.max_speed_h_fps if p.max_speed_h_fps is None else p.max_speed_h_fps
    v = add_vehicle(mb, p.vehicle, np.asarray(p.state0, float), vmax, s, big_m)
    w, z = v.state[:, 0], v.state[:, 1]
    gw, gz = float(p.goal_wz[0]), float(p.goal_wz[1])
    timebin = mb.binary("TimeBin", h + 1)
    for name, var, g, margin in (("arrive-w", w, gw, p.margin_w_ft), ("arrive-z", z, gz, p.margin_z_ft)):
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            m = big_m.upper(var[:, None], np.full((h + 1, 1), sign), sign * g + margin)
            mb.rows(f"{name}-{side}", np.stack([var, timebin], 1),
                    np.stack([np.full(h + 1, sign), m], 1), -INF, sign * g + margin + m)  # (3.30)-(3.33)
    if p.stay:
        add_stay(mb, "stay", timebin)                                            # eq. (1.19)
    else:
        mb.rows("arrive-once", timebin[None, :], 1.0, -INF, 1.0)
    werr = mb.var("werr", h + 1, 0.0)
    mb.rows("werr-upper", np.stack([w, werr], 1), [1.0, -1.0], -INF, gw)         # eq. (3.34)
    mb.rows("werr-lower", np.stack([w, werr], 1), [-1.0, -1.0], -INF, -gw)       # eq. (3.35)
    zplus = mb.var("zplus", h + 1, 0.0)
    zminus = mb.var("zminus", h + 1, 0.0)
    _add_segments(mb, p, w, z, zplus, zminus, big_m, h)                          # (3.36)-(3.46)
    wts = arrival_weights(h, k)
    mb.offset += float(wts.sum())
    mb.minimize(timebin, -wts)                                                   # eq. (3.47)
    mb.minimize(werr, 1.0)
    mb.minimize(zminus, k * h if p.c1 is None else p.c1)
    mb.minimize(zplus, k * h if p.c2 is None else p.c2)
    if p.center_weight > 0:
        _add_center(mb, p, z, h)
    scale = 1.0 / k if s.fast else 1.0
    return Formulation("contour", scaled(mb, scale), scale, h, s.fast, time.perf_counter() - t0,
                       p.vehicle, np.asarray(p.state0, float))


def _add_center(mb: ModelBuilder, p: Contour, z: NDArray, h: int) -> None:
    """zdev[t] >= |z[t] - r(w_t)|, w_t at the start speed, with weight center_weight."""
    w0, vw0 = float(p.state0[0]), float(p.state0[2])
    dt = p.vehicle.dt_s
    w_pred = np.clip(w0 + max(vw0, 0.0) * dt * np.arange(h + 1), None, float(p.goal_wz[0]))
    ref = np.interp(w_pred, p.w_ft, p.z_ft) + p.height_ft
    zdev = mb.var("zdev", h + 1, 0.0)
    mb.rows("center-upper", np.stack([z, zdev], 1), [1.0, -1.0], -INF, ref)
    mb.rows("center-lower", np.stack([z, zdev], 1), [-1.0, -1.0], -INF, -ref)
    mb.minimize(zdev[1:], p.center_weight)


def _add_segments(mb: ModelBuilder, p: Contour, w: NDArray, z: NDArray, zplus: NDArray,
                  zminus: NDArray, big_m: BigM, h: int) -> None:
    """wBin[t, i]: which piece of the reference the vehicle is over; excess and shortage."""
    wi, zi = np.asarray(p.w_ft, float), np.asarray(p.z_ft, float) + p.height_ft
    npt = len(wi)
    alpha = np.diff(zi) / np.diff(wi)
    wbin = mb.binary("wBin", (h + 1, npt + 1))
    mb.rows("wbin-one", wbin, 1.0, 1.0, 1.0)                                     # eq. (3.40)
    if big_m.k is None:     # fast: a piece the vehicle cannot be over at step t is excluded
        lb, ub = mb.bounds()
        w_lo, w_hi = lb[w][:, None], ub[w][:, None]
        left = np.concatenate([[-np.inf], wi])[None, :]
        right = np.concatenate([wi, [np.inf]])[None, :]
        mb.tighten_upper(wbin, np.where((w_hi < left) | (w_lo > right), 0.0, 1.0))
    ones = np.ones(h + 1)

    def located(name: str, i: int, sign: float, bound: float) -> None:
        # sign * w <= sign * bound + M (1 - wBin[t, i])
        m = big_m.upper(w[:, None], np.full((h + 1, 1), sign), sign * bound)
        mb.rows(name, np.stack([w, wbin[:, i]], 1), np.stack([sign * ones, m], 1),
                -INF, sign * bound + m)

    located("w-before", 0, 1.0, wi[0])                                           # eq. (3.36)
    for i in range(npt - 1):
        located(f"w-seg{i + 1}-after", i + 1, -1.0, wi[i])                      # eq. (3.37)
        located(f"w-seg{i + 1}-before", i + 1, 1.0, wi[i + 1])                  # eq. (3.38)
    located("w-after", npt, -1.0, wi[-1])                                        # eq. (3.39)
    # reference on piece i: r(w) = a_i w + b_i (flat before the first and after the last point)
    slopes = np.concatenate([[0.0], alpha, [0.0]])
    offsets = np.concatenate([[zi[0]], zi[:-1] - alpha * wi[:-1], [zi[-1]]])
    for i, (a, b) in enumerate(zip(slopes, offsets)):
        for name, sign, err, margin in (("excess", 1.0, zplus, p.margin_plus_ft),
                                        ("shortage", -1.0, zminus, p.margin_minus_ft)):
            # sign (z - a w - b) - err <= margin + M (1 - wBin[t, i])     eqs. (3.41)-(3.46)
            cols = np.stack([z, w, err], 1)
            coefs = np.stack([sign * ones, -sign * a * ones, -ones], 1)
            m = big_m.upper(cols[:, :2], coefs[:, :2], margin + sign * b)
            mb.rows(f"{name}-seg{i}", np.hstack([cols, wbin[:, i][:, None]]),
                    np.hstack([coefs, m[:, None]]), -INF, margin + sign * b + m)
