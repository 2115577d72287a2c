"""The MILP blocks of thesis §2.4.2, each written once and composed by every formulation.

Every block adds one family of rows to a :class:`ModelBuilder` with numpy
arrays. Names follow the thesis symbols (``dyn-hover-upper``, ``HovBin``).
A block's big-M is either the thesis's single K (``as written``) or a value
per row computed from the variables' bounds (:func:`row_big_m`), which is the
smallest M that still relaxes the row.

Norms are C-sided polygons: the projection of (north, east) on direction
k is ``north * sin(2 pi k / C) + east * cos(2 pi k / C)`` (thesis eq. 2.7).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...missions.errors import ModelError
from ..vehicle import Mode
from .lp import INF, ModelBuilder


def polygon(c: int) -> tuple[NDArray, NDArray]:
    """(sin, cos) of 2 pi k / C for k = 1..C."""
    th = 2 * np.pi * np.arange(1, c + 1) / c
    s, co = np.sin(th), np.cos(th)
    # exact zeros instead of 1e-16 round-off (which solvers warn about, one line each)
    return np.where(np.abs(s) < 1e-12, 0.0, s), np.where(np.abs(co) < 1e-12, 0.0, co)


def polygon_norm(north: NDArray, east: NDArray, c: int) -> NDArray:
    """The C-sided polygon norm the MILP uses: max_k of the projections."""
    s, co = polygon(c)
    return np.max(np.multiply.outer(north, s) + np.multiply.outer(east, co), axis=-1)


def row_big_m(mb_lb: NDArray, mb_ub: NDArray, cols: NDArray, coefs: NDArray) -> tuple[NDArray, NDArray]:
    """For rows sum coefs * x[cols]: (max over the box of the row, min over it), per row."""
    lo, hi = mb_lb[cols], mb_ub[cols]
    top = np.where(coefs > 0, coefs * hi, coefs * lo)
    bottom = np.where(coefs > 0, coefs * lo, coefs * hi)
    with np.errstate(invalid="ignore"):
        return np.nansum(np.where(coefs == 0, 0.0, top), 1), np.nansum(np.where(coefs == 0, 0.0, bottom), 1)


class BigM:
    """Big-M policy: the thesis's constant K, or per row from the variable bounds.

    With ``k`` None every relaxed row gets the least M that relaxes it over the
    bounds of its variables (which the formulation must then declare first).
    """

    def __init__(self, mb: ModelBuilder, k: float | None):
        self.mb, self.k = mb, k

    def upper(self, cols: NDArray, coefs: NDArray, rhs: NDArray | float) -> NDArray:
        """M such that sum coefs x <= rhs + M holds for every x in the box."""
        if self.k is not None:
            return np.full(cols.shape[0], self.k)
        lb, ub = self.mb.bounds()
        top, _ = row_big_m(lb, ub, cols, coefs)
        if not np.all(np.isfinite(top)):
            raise ModelError("a relaxed row has unbounded variables: give them bounds")
        # a row the box already satisfies needs no M: 0 takes the binary out of it (an M
        # of 1e-6 next to O(1) coefficients gave SCIP "unresolved numerical troubles")
        m = top - rhs
        return np.where(m > 0.0, m + 1e-6, 0.0)


def add_initial_state(mb: ModelBuilder, state: NDArray, state0: NDArray) -> None:
    """Eq. (2.1): state[0, s] = state0[s]."""
    mb.rows("init", state[0][:, None], 1.0, state0, state0)                      # eq. (2.1)


def _residual(state: NDArray, inp: NDArray, mode: Mode) -> tuple[NDArray, NDArray]:
    """Rows state[t+1, s] - sum_p A[s, p] state[t, p] - sum_i B[s, i] input[t, i], all t, s."""
    h, n = inp.shape[0], state.shape[1]
    m = inp.shape[1]
    cols = np.concatenate([state[1:, :, None],
                           np.broadcast_to(state[:-1, None, :], (h, n, n)),
                           np.broadcast_to(inp[:, None, :], (h, n, m))], axis=2)
    coefs = np.concatenate([np.ones((h, n, 1)), np.broadcast_to(-mode.a, (h, n, n)),
                            np.broadcast_to(-mode.b, (h, n, m))], axis=2)
    return cols.reshape(h * n, -1), coefs.reshape(h * n, -1)


def add_moded_dynamics(mb: ModelBuilder, state: NDArray, inp: NDArray, hov: NDArray | None,
                       hover: Mode, cruise: Mode, big_m: BigM) -> None:
    """Eqs. (2.2)-(2.5): hover dynamics where HovBin[t] = 1, cruise dynamics otherwise.

    With ``hov`` None (both modes the same LTI pair) the dynamics are plain equalities.
    """
    if hov is None:
        cols, coefs = _residual(state, inp, hover)
        mb.rows("dyn", cols, coefs, 0.0, 0.0)
        return
    n = state.shape[1]
    hb = np.repeat(hov[:-1], n)[:, None]
    for name, mode, on in (("hover", hover, 1.0), ("cruise", cruise, 0.0)):
        cols, coefs = _residual(state, inp, mode)
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            m = big_m.upper(cols, sign * coefs, 0.0)
            # hover: r <= K (1 - HovBin)  -> r + K HovBin <= K          eqs. (2.2), (2.3)
            # cruise: r <= K HovBin       -> r - K HovBin <= 0          eqs. (2.4), (2.5)
            kcoef = m if on else -m
            mb.rows(f"dyn-{name}-{side}", np.hstack([cols, hb]),
                    np.hstack([sign * coefs, kcoef[:, None]]), -INF, m * on)


def _projections(north: NDArray, east: NDArray, c: int) -> tuple[NDArray, NDArray]:
    """(T*C, 2) cols and coefs of north * sin_k + east * cos_k for every t, k."""
    s, co = polygon(c)
    t = north.shape[0]
    cols = np.stack([np.repeat(north, c), np.repeat(east, c)], axis=1)
    coefs = np.stack([np.tile(s, t), np.tile(co, t)], axis=1)
    return cols, coefs


def add_mode_switching(mb: ModelBuilder, vn: NDArray, ve: NDArray, hov: NDArray, cir: NDArray,
                       vlim: float, c: int, big_m: BigM) -> None:
    """Eqs. (2.7)-(2.9): HovBin[t] = 1 exactly when the horizontal speed is below vlim."""
    cols, coefs = _projections(vn, ve, c)
    hb = np.repeat(hov, c)[:, None]
    cb = cir.reshape(-1, 1)
    m = big_m.upper(cols, coefs, vlim)
    mb.rows("mode-hover", np.hstack([cols, hb]), np.hstack([coefs, m[:, None]]),
            -INF, vlim + m)                                                      # eq. (2.7)
    m2 = big_m.upper(cols, coefs, -vlim)
    mb.rows("mode-cruise", np.hstack([cols, cb, hb]),
            np.hstack([coefs, -m2[:, None], -m2[:, None]]), -INF, -vlim)         # eq. (2.8)
    kk = 1.0 if big_m.k is None else big_m.k      # sum CirBin <= C: M = 1 relaxes it
    mb.rows("mode-cir", np.hstack([cir, hov[:, None]]),
            np.hstack([np.ones(cir.shape), -np.full((len(hov), 1), kk)]), -INF, c - 1)  # eq. (2.9)
    if big_m.k is None:
        # symmetry breaking that keeps the optimum: CirBin is irrelevant in hover, so fix
        # it to 1 there; in cruise exactly one direction carries the speed
        mb.rows("mode-cir-hover", np.stack([cir.ravel(), np.repeat(hov, c)], 1), [1.0, -1.0],
                0.0, INF)
        mb.rows("mode-cir-one", np.hstack([cir, hov[:, None]]),
                np.hstack([np.ones(cir.shape), -np.ones((len(hov), 1))]), c - 1, c - 1)


def add_soft_polygon_limit(mb: ModelBuilder, name: str, north: NDArray, east: NDArray,
                           limit: NDArray | float, slack: NDArray, c: int) -> None:
    """Eqs. (2.10)-(2.11) and (2.15)-(2.16): polygon norm <= limit + slack, slack >= 0.

    ``limit`` is a constant or an array of variable indices (maxah[t]).
    """
    cols, coefs = _projections(north, east, c)
    sl = np.repeat(slack, c)[:, None]
    if isinstance(limit, np.ndarray) and limit.dtype.kind in "iu":
        lim = np.repeat(limit, c)[:, None]
        mb.rows(name, np.hstack([cols, sl, lim]),
                np.hstack([coefs, -np.ones((len(cols), 1)), -np.ones((len(cols), 1))]), -INF, 0.0)
    else:
        mb.rows(name, np.hstack([cols, sl]), np.hstack([coefs, -np.ones((len(cols), 1))]),
                -INF, np.repeat(np.broadcast_to(limit, north.shape), c))


def add_soft_range(mb: ModelBuilder, name: str, value: NDArray, lo: float | NDArray,
                   hi: float | NDArray, slack: NDArray) -> None:
    """Eqs. (2.12)-(2.14) and (2.17)-(2.19): value - hi <= slack, lo - value <= slack."""
    mb.rows(f"{name}-upper", np.stack([value, slack], 1), [1.0, -1.0], -INF, hi)
    mb.rows(f"{name}-lower", np.stack([value, slack], 1), [-1.0, -1.0], -INF, -lo)


def add_moded_value(mb: ModelBuilder, name: str, value: NDArray, hov: NDArray,
                    v_hover: float, v_cruise: float, big_m: BigM) -> None:
    """Eqs. (2.20)-(2.23): value[t] = v_hover where HovBin[t] = 1, v_cruise otherwise."""
    m = abs(v_hover - v_cruise) + 1e-6 if big_m.k is None else big_m.k
    cols = np.stack([value, hov], 1)
    mb.rows(f"{name}-hover-upper", cols, [1.0, m], -INF, v_hover + m)            # eq. (2.20)
    mb.rows(f"{name}-hover-lower", cols, [-1.0, m], -INF, -v_hover + m)          # eq. (2.21)
    mb.rows(f"{name}-cruise-upper", cols, [1.0, -m], -INF, v_cruise)             # eq. (2.22)
    mb.rows(f"{name}-cruise-lower", cols, [-1.0, -m], -INF, -v_cruise)           # eq. (2.23)


def add_distance(mb: ModelBuilder, name: str, pn: NDArray, pe: NDArray, pu: NDArray,
                 goal: NDArray, err_h: NDArray, err_z: NDArray, c: int) -> None:
    """Eqs. (2.24)-(2.28): polygon distance to ``goal`` <= err_h, |dz| <= err_z."""
    cols, coefs = _projections(pn, pe, c)
    s, co = polygon(c)
    g = np.tile(goal[0] * s + goal[1] * co, len(pn))
    # (g - p) . dir <= err  ->  -p . dir - err <= -g . dir
    mb.rows(f"{name}-h", np.hstack([cols, np.repeat(err_h, c)[:, None]]),
            np.hstack([-coefs, -np.ones((len(cols), 1))]), -INF, -g)            # eq. (2.24)
    mb.rows(f"{name}-z-upper", np.stack([pu, err_z], 1), [-1.0, -1.0], -INF, -goal[2])   # (2.26)
    mb.rows(f"{name}-z-lower", np.stack([pu, err_z], 1), [1.0, -1.0], -INF, goal[2])     # (2.27)


def add_arrival(mb: ModelBuilder, name: str, pn: NDArray, pe: NDArray, pu: NDArray,
                goal: NDArray, timebin: NDArray, c: int, big_m: BigM,
                margin_h_ft: float = 0.0, margin_z_ft: float = 0.0, once: bool = True) -> None:
    """Eqs. (2.29)-(2.32): TimeBin[t] = 1 only where the vehicle is at ``goal``.

    Margins as eqs. (1.20)-(1.25). With ``once`` the binaries sum to at most
    one (eq. 2.32); without, the caller adds its own logic (the stay variant).
    """
    cols, coefs = _projections(pn, pe, c)
    s, co = polygon(c)
    g = np.tile(goal[0] * s + goal[1] * co, len(pn))
    tb = np.repeat(timebin, c)[:, None]
    m = big_m.upper(cols, -coefs, margin_h_ft - g)
    mb.rows(f"{name}-h", np.hstack([cols, tb]), np.hstack([-coefs, m[:, None]]),
            -INF, margin_h_ft - g + m)                                           # eq. (2.29)
    pz = pu[:, None]
    mz_up = big_m.upper(pz, -np.ones_like(pz, float), margin_z_ft - goal[2])
    mz_lo = big_m.upper(pz, np.ones_like(pz, float), margin_z_ft + goal[2])
    mb.rows(f"{name}-z-upper", np.stack([pu, timebin], 1),
            np.stack([-np.ones(len(pu)), mz_up], 1), -INF, margin_z_ft - goal[2] + mz_up)  # (2.30)
    mb.rows(f"{name}-z-lower", np.stack([pu, timebin], 1),
            np.stack([np.ones(len(pu)), mz_lo], 1), -INF, margin_z_ft + goal[2] + mz_lo)   # (2.31)
    if big_m.k is None:     # fast: no arrival where the goal is out of reach of the box
        lb, ub = mb.bounds()
        mh, mz = margin_h_ft + 1e-6, margin_z_ft + 1e-6
        out = ((goal[0] < lb[pn] - mh) | (goal[0] > ub[pn] + mh)
               | (goal[1] < lb[pe] - mh) | (goal[1] > ub[pe] + mh)
               | (goal[2] < lb[pu] - mz) | (goal[2] > ub[pu] + mz))
        mb.tighten_upper(timebin, np.where(out, 0.0, 1.0))
    if once:
        mb.rows(f"{name}-once", timebin[None, :], 1.0, -INF, 1.0)               # eq. (2.32)


def add_stay(mb: ModelBuilder, name: str, timebin: NDArray) -> None:
    """Eq. (1.19): once arrived, stay: TimeBin[t + 1] >= TimeBin[t]."""
    mb.rows(name, np.stack([timebin[1:], timebin[:-1]], 1), [1.0, -1.0], 0.0, INF)  # eq. (1.19)


def add_abs(mb: ModelBuilder, name: str, value: NDArray, absval: NDArray) -> None:
    """absval >= |value| (for the 0.001 |input| term of eq. 2.33)."""
    v, a = value.ravel(), absval.ravel()
    mb.rows(f"{name}-pos", np.stack([a, v], 1), [1.0, -1.0], 0.0, INF)
    mb.rows(f"{name}-neg", np.stack([a, v], 1), [1.0, 1.0], 0.0, INF)


def add_input_rate(mb: ModelBuilder, name: str, inp: NDArray, prev: NDArray, absval: NDArray
                   ) -> None:
    """absval[t] >= |input[t] - input[t - 1]|, with input[-1] = ``prev`` (the command
    flown while the plan is computed): the move-suppression term of a hover arrival."""
    a, u = absval.ravel(), inp.ravel()
    m = inp.shape[1]
    later, earlier = inp[1:].ravel(), inp[:-1].ravel()
    for sign, tag in ((1.0, "pos"), (-1.0, "neg")):
        mb.rows(f"{name}-{tag}-0", np.stack([a[:m], u[:m]], 1), [1.0, -sign], -sign * prev, INF)
        mb.rows(f"{name}-{tag}", np.stack([a[m:], later, earlier], 1), [1.0, -sign, sign],
                0.0, INF)
