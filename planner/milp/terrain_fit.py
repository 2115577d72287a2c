"""Terrain model, thesis §3.2.1, eqs. 3.22-3.29: a piecewise-linear profile above the real one.

minimize   sum_k (z[k] - zi[k])                 least total raise          eq. (3.29)
subject to z[1] = zi[1], z[n] = zi[n]            both ends kept             (3.22), (3.23)
           z[k+1] = alpha[k] (wi[k+1] - wi[k]) + z[k]                       (3.24)
           |alpha[k+1] - alpha[k]| <= K alphaBin[k]  slope changes          (3.25), (3.26)
           sum_k alphaBin[k] <= alpha_nbrlim - 1     at most alpha_nbrlim segments (3.27)
           zi[k] <= z[k]                              above the real terrain (3.28)

The fast build bounds every height by the objective of a fit it constructs
(:func:`tent_objective`): at the optimum sum_k (z[k] - zi[k]) is at most that
objective F and every term is >= 0, so zi[k] <= z[k] <= zi[k] + F and each slope
lies in [(zi[k+1] - zi[k] - F) / dw[k], (zi[k+1] + F - zi[k]) / dw[k]]. These
bounds, not K, give the big-M of each slope-change row; they hold for any data
and spacing (a cliff next to a 1 ft spacing only widens them), so the fast
build has the optimum of the as-written one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...missions.errors import ModelError
from .blocks import BigM, add_indicator_rows
from .formulation import Formulation, Settings
from .lp import INF, ModelBuilder
from .scip_tuning import primal_heuristics, scip_settings


@dataclass(frozen=True)
class TerrainFit:
    w_ft: NDArray          # (n,) increasing abscissae along the track
    z_ft: NDArray          # (n,) terrain heights
    max_segments: int      # alpha_nbrlim


def tent_objective(w: NDArray, zi: NDArray, max_segments: int) -> float:
    """The raise of the best straight line or two-segment "tent" above the data (a feasible fit).

    The tent breaks at a data abscissa w[k]; its apex is the lowest height from
    which both lines clear every point on their side. With one segment only the
    straight line is a candidate; if it does not clear the data the model is
    infeasible and 0 is returned (any bound is then exact).
    """
    n = len(w)
    line = zi[0] + (zi[-1] - zi[0]) * (w - w[0]) / (w[-1] - w[0])
    best = float((line - zi).sum()) if (line >= zi - 1e-9).all() else np.inf
    if max_segments >= 2 and n > 2:
        k = np.arange(1, n - 1)[:, None]                       # apex index, one row each
        j = np.arange(n)[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = zi[0] + (zi[None, :] - zi[0]) * (w[k] - w[0]) / (w[None, :] - w[0])
            right = zi[-1] + (zi[None, :] - zi[-1]) * (w[-1] - w[k]) / (w[-1] - w[None, :])
        need = np.where((j > 0) & (j <= k), left, -np.inf)
        need = np.maximum(need, np.where((j >= k) & (j < n - 1), right, -np.inf)).max(1)
        apex = np.maximum(need, zi[k[:, 0]])
        wk = w[k[:, 0]][:, None]
        up = zi[0] + (apex[:, None] - zi[0]) * (w[None, :] - w[0]) / (wk - w[0])
        down = zi[-1] + (apex[:, None] - zi[-1]) * (w[-1] - w[None, :]) / (w[-1] - wk)
        tent = np.where(j <= k, up, down)
        best = min(best, float((tent - zi[None, :]).sum(1).min()))
    return 0.0 if not np.isfinite(best) else max(best, 0.0)


def build_terrain_fit(p: TerrainFit, s: Settings = Settings()) -> Formulation:
    t0 = time.perf_counter()
    w, zi = np.asarray(p.w_ft, float), np.asarray(p.z_ft, float)
    n = len(w)
    if n < 2 or np.any(np.diff(w) <= 0):
        raise ModelError("terrain points need at least two strictly increasing abscissae")
    mb = ModelBuilder()
    dw = np.diff(w)
    if s.fast:       # exact: no fit at least as good as the tent rises above zi + F
        raise_ft = tent_objective(w, zi, p.max_segments) * (1 + 1e-9) + 1e-6
        a_lo, a_hi = (np.diff(zi) - raise_ft) / dw, (np.diff(zi) + raise_ft) / dw
        z_hi = zi + raise_ft
    else:
        a_lo, a_hi, z_hi = np.full(n - 1, -INF), np.full(n - 1, INF), np.full(n, INF)
    z = mb.var("z", n, zi, z_hi)                                                # eq. (3.28)
    alpha = mb.var("alpha", n - 1, a_lo, a_hi)
    abin = mb.binary("alphaBin", max(n - 2, 0))
    mb.rows("start", np.array([[z[0]]]), 1.0, zi[0], zi[0], eq="3.22")           # eq. (3.22)
    mb.rows("end", np.array([[z[-1]]]), 1.0, zi[-1], zi[-1], eq="3.23")          # eq. (3.23)
    mb.rows("slope", np.stack([z[1:], alpha, z[:-1]], 1),
            np.stack([np.ones(n - 1), -dw, -np.ones(n - 1)], 1), 0.0, 0.0, eq="3.24")  # eq. (3.24)
    if n > 2:
        m_up = a_hi[1:] - a_lo[:-1] if s.fast else np.full(n - 2, s.big_m)
        m_down = a_hi[:-1] - a_lo[1:] if s.fast else np.full(n - 2, s.big_m)
        cols = np.stack([alpha[1:], alpha[:-1], abin], 1)
        one = np.ones(n - 2)
        # a slope changes only where alphaBin[k] = 1
        add_indicator_rows(mb, "change-up", cols[:, :2], np.stack([one, -one], 1), 0.0, BigM(mb, None),
                           off=(abin,), m=m_up, eq="3.25")                         # eq. (3.25)
        add_indicator_rows(mb, "change-down", cols[:, :2], np.stack([-one, one], 1), 0.0, BigM(mb, None),
                           off=(abin,), m=m_down, eq="3.26")                       # eq. (3.26)
        mb.rows("segments", abin[None, :], 1.0, -INF, p.max_segments - 1, eq="3.27")  # eq. (3.27)
    mb.minimize(z, 1.0)                                                          # eq. (3.29)
    mb.offset -= float(zi.sum())
    model = mb.freeze(primal_heuristics("terrain_fit", s), scip_settings("terrain_fit", s))
    return Formulation("terrain_fit", model, 1.0, 0, s.fast, time.perf_counter() - t0)


def fitted_profile(f: Formulation, x: NDArray) -> tuple[NDArray, NDArray]:
    """(z (n,), slopes (n-1,)) of a solution."""
    return f.model.block(x, "z"), f.model.block(x, "alpha")
