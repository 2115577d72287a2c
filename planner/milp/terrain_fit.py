"""Terrain model, thesis §3.2.1, eqs. 3.22-3.29: a piecewise-linear profile above the real one.

minimize   sum_k (z[k] - zi[k])                 least total raise          eq. (3.29)
subject to z[1] = zi[1], z[n] = zi[n]            both ends kept             (3.22), (3.23)
           z[k+1] = alpha[k] (wi[k+1] - wi[k]) + z[k]                       (3.24)
           |alpha[k+1] - alpha[k]| <= K alphaBin[k]  slope changes          (3.25), (3.26)
           sum_k alphaBin[k] <= alpha_nbrlim - 1     at most alpha_nbrlim segments (3.27)
           zi[k] <= z[k]                              above the real terrain (3.28)

The fast build bounds the slopes by what the data can ask for and uses that
bound, not K, as the big-M.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .formulation import Formulation, Settings
from .lp import INF, ModelBuilder


@dataclass(frozen=True)
class TerrainFit:
    w_ft: NDArray          # (n,) increasing abscissae along the track
    z_ft: NDArray          # (n,) terrain heights
    max_segments: int      # alpha_nbrlim


def build_terrain_fit(p: TerrainFit, s: Settings = Settings()) -> Formulation:
    t0 = time.perf_counter()
    w, zi = np.asarray(p.w_ft, float), np.asarray(p.z_ft, float)
    n = len(w)
    if n < 2 or np.any(np.diff(w) <= 0):
        raise ValueError("terrain points need at least two strictly increasing abscissae")
    mb = ModelBuilder()
    dw = np.diff(w)
    # any profile above the data through the ends can be raised no higher than the
    # highest point reached from an end at the steepest slope the data has
    slope_max = 2.0 * (np.ptp(zi) / dw.min() + 1.0)
    z_hi = zi.max() + slope_max * (w[-1] - w[0])
    z = mb.var("z", n, zi, z_hi if s.fast else INF)                             # eq. (3.28)
    alpha = mb.var("alpha", n - 1, -slope_max if s.fast else -INF, slope_max if s.fast else INF)
    abin = mb.binary("alphaBin", max(n - 2, 0))
    mb.rows("ends", np.array([[z[0]], [z[-1]]]), 1.0, [zi[0], zi[-1]], [zi[0], zi[-1]])  # (3.22)-(3.23)
    mb.rows("slope", np.stack([z[1:], alpha, z[:-1]], 1),
            np.stack([np.ones(n - 1), -dw, -np.ones(n - 1)], 1), 0.0, 0.0)      # eq. (3.24)
    if n > 2:
        m = 2.0 * slope_max if s.fast else s.big_m
        cols = np.stack([alpha[1:], alpha[:-1], abin], 1)
        mb.rows("change-up", cols, [1.0, -1.0, -m], -INF, 0.0)                  # eq. (3.25)
        mb.rows("change-down", cols, [-1.0, 1.0, -m], -INF, 0.0)                # eq. (3.26)
        mb.rows("segments", abin[None, :], 1.0, -INF, p.max_segments - 1)       # eq. (3.27)
    mb.minimize(z, 1.0)                                                          # eq. (3.29)
    mb.offset -= float(zi.sum())
    return Formulation("terrain_fit", mb.freeze(), 1.0, 0, s.fast, time.perf_counter() - t0)


def fitted_profile(f: Formulation, x: NDArray) -> tuple[NDArray, NDArray]:
    """(z (n,), slopes (n-1,)) of a solution."""
    return f.model.block(x, "z"), f.model.block(x, "alpha")
