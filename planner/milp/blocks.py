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


def add_indicator_rows(mb: ModelBuilder, name: str, cols: NDArray, coefs: NDArray,
                       rhs: NDArray | float, big_m: BigM, on: tuple[NDArray, ...] = (),
                       off: tuple[NDArray, ...] = (), m: NDArray | float | None = None,
                       eq: str | None = None) -> None:
    """Rows ``coefs . x <= rhs + M sum_on (1 - b) + M sum_off b``: the thesis's big-M rows.

    Each row holds when its ``on`` binaries are 1 and its ``off`` binaries 0 and
    is relaxed otherwise (``on``, ``off``: one binary column per row each). M is
    ``m`` when given (a constant or one per row), else the big-M policy's least
    value for the row over the variable bounds (:meth:`BigM.upper`).
    """
    r = cols.shape[0]
    mm = big_m.upper(cols, coefs, rhs) if m is None else np.broadcast_to(np.asarray(m, float), (r,))
    bins = [np.broadcast_to(b, (r,))[:, None] for b in (*on, *off)]
    ks = [mm[:, None]] * len(on) + [-mm[:, None]] * len(off)
    mb.rows(name, np.hstack([cols, *bins]), np.hstack([coefs, *ks]), -INF,
            rhs + mm * len(on), eq=eq)


def add_initial_state(mb: ModelBuilder, state: NDArray, state0: NDArray) -> None:
    """Eq. (2.1): state[0, s] = state0[s]."""
    mb.rows("init", state[0][:, None], 1.0, state0, state0, eq="2.1")           # eq. (2.1)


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


DYNAMICS_EQS = {("hover", "upper"): "2.2", ("hover", "lower"): "2.3",
                ("cruise", "upper"): "2.4", ("cruise", "lower"): "2.5"}


def add_moded_dynamics(mb: ModelBuilder, state: NDArray, inp: NDArray, hov: NDArray | None,
                       hover: Mode, cruise: Mode, big_m: BigM, drift: NDArray | None = None
                       ) -> None:
    """Eqs. (2.2)-(2.5): hover dynamics where HovBin[t] = 1, cruise dynamics otherwise.

    With ``hov`` None (both modes the same LTI pair) the dynamics are plain equalities.
    ``drift`` (n,): an estimated disturbance's per-step state change, the residual's
    value instead of 0 (x+ = A x + B u + drift; beyond the thesis).
    """
    h, n = inp.shape[0], state.shape[1]
    rhs = np.zeros(h * n) if drift is None else np.tile(np.asarray(drift, float), h)
    if hov is None:
        cols, coefs = _residual(state, inp, hover)
        mb.rows("dyn", cols, coefs, rhs, rhs, eq="2.2")   # eq. (2.2) with eq. (2.3): one mode
        return
    hb = np.repeat(hov[:-1], n)
    for name, mode, on in (("hover", hover, True), ("cruise", cruise, False)):
        cols, coefs = _residual(state, inp, mode)
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            # hover: r <= K (1 - HovBin), eq. (2.2), eq. (2.3); cruise: r <= K HovBin, eq. (2.4), eq. (2.5)
            add_indicator_rows(mb, f"dyn-{name}-{side}", cols, sign * coefs, sign * rhs, big_m,
                               on=(hb,) if on else (), off=() if on else (hb,),
                               eq=DYNAMICS_EQS[name, side])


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
    hb = np.repeat(hov, c)
    add_indicator_rows(mb, "mode-hover", cols, coefs, vlim, big_m, on=(hb,), eq="2.7")  # eq. (2.7)
    # -v.dir_k <= -vlim + M CirBin[t, k] + M HovBin[t]: in cruise one direction exceeds vlim
    add_indicator_rows(mb, "mode-cruise", cols, coefs, -vlim, big_m, off=(cir.ravel(), hb),
                       eq="2.8")                                                 # eq. (2.8)
    kk = 1.0 if big_m.k is None else big_m.k      # sum CirBin <= C: M = 1 relaxes it
    add_indicator_rows(mb, "mode-cir", cir, np.ones(cir.shape), c - 1, big_m, off=(hov,), m=kk,
                       eq="2.9")                                                 # eq. (2.9)
    if big_m.k is None:
        # symmetry breaking that keeps the optimum: CirBin is irrelevant in hover, so fix
        # it to 1 there; in cruise exactly one direction carries the speed
        mb.rows("mode-cir-hover", np.stack([cir.ravel(), np.repeat(hov, c)], 1), [1.0, -1.0],
                0.0, INF)
        mb.rows("mode-cir-one", np.hstack([cir, hov[:, None]]),
                np.hstack([np.ones(cir.shape), -np.ones((len(hov), 1))]), c - 1, c - 1)


def add_soft_polygon_limit(mb: ModelBuilder, name: str, north: NDArray, east: NDArray,
                           limit: NDArray | float, slack: NDArray, c: int,
                           eq: str | None = None) -> None:
    """Eq. (2.10) (speed) and eq. (2.15) (acceleration): polygon norm <= limit + slack;
    the slack's bound >= 0 (eq. (2.11), eq. (2.16)) is the caller's.

    ``limit`` is a constant or an array of variable indices (maxah[t]).
    """
    cols, coefs = _projections(north, east, c)
    sl = np.repeat(slack, c)[:, None]
    if isinstance(limit, np.ndarray) and limit.dtype.kind in "iu":
        lim = np.repeat(limit, c)[:, None]
        mb.rows(name, np.hstack([cols, sl, lim]),
                np.hstack([coefs, -np.ones((len(cols), 1)), -np.ones((len(cols), 1))]), -INF, 0.0,
                eq=eq)
    else:
        mb.rows(name, np.hstack([cols, sl]), np.hstack([coefs, -np.ones((len(cols), 1))]),
                -INF, np.repeat(np.broadcast_to(limit, north.shape), c), eq=eq)


def add_soft_range(mb: ModelBuilder, name: str, value: NDArray, lo: float | NDArray,
                   hi: float | NDArray, slack: NDArray,
                   eqs: tuple[str, str] | tuple[None, None] = (None, None)) -> None:
    """value - hi <= slack, lo - value <= slack: eq. (2.12) and eq. (2.13) for the vertical
    speed, eq. (2.17) and eq. (2.18) for the vertical acceleration (``eqs``: upper, lower)."""
    mb.rows(f"{name}-upper", np.stack([value, slack], 1), [1.0, -1.0], -INF, hi, eq=eqs[0])
    mb.rows(f"{name}-lower", np.stack([value, slack], 1), [-1.0, -1.0], -INF, -lo, eq=eqs[1])


def add_moded_value(mb: ModelBuilder, name: str, value: NDArray, hov: NDArray,
                    v_hover: float, v_cruise: float, big_m: BigM) -> None:
    """Eqs. (2.20)-(2.23): value[t] = v_hover where HovBin[t] = 1, v_cruise otherwise."""
    m = abs(v_hover - v_cruise) + 1e-6 if big_m.k is None else big_m.k
    cols = np.stack([value, hov], 1)
    mb.rows(f"{name}-hover-upper", cols, [1.0, m], -INF, v_hover + m, eq="2.20")     # eq. (2.20)
    mb.rows(f"{name}-hover-lower", cols, [-1.0, m], -INF, -v_hover + m, eq="2.21")   # eq. (2.21)
    mb.rows(f"{name}-cruise-upper", cols, [1.0, -m], -INF, v_cruise, eq="2.22")      # eq. (2.22)
    mb.rows(f"{name}-cruise-lower", cols, [-1.0, -m], -INF, -v_cruise, eq="2.23")    # eq. (2.23)


def add_distance(mb: ModelBuilder, name: str, pn: NDArray, pe: NDArray, pu: NDArray,
                 goal: NDArray, err_h: NDArray, err_z: NDArray, c: int) -> None:
    """Polygon distance to ``goal`` <= err_h (eq. (2.24)), |dz| <= err_z (eq. (2.26),
    eq. (2.27)); the errors' bounds >= 0 (eq. (2.25), eq. (2.28)) are the caller's."""
    cols, coefs = _projections(pn, pe, c)
    s, co = polygon(c)
    g = np.tile(goal[0] * s + goal[1] * co, len(pn))
    # (g - p) . dir <= err  ->  -p . dir - err <= -g . dir
    mb.rows(f"{name}-h", np.hstack([cols, np.repeat(err_h, c)[:, None]]),
            np.hstack([-coefs, -np.ones((len(cols), 1))]), -INF, -g, eq="2.24")  # eq. (2.24)
    mb.rows(f"{name}-z-upper", np.stack([pu, err_z], 1), [-1.0, -1.0], -INF, -goal[2],
            eq="2.26")                                                           # eq. (2.26)
    mb.rows(f"{name}-z-lower", np.stack([pu, err_z], 1), [1.0, -1.0], -INF, goal[2],
            eq="2.27")                                                           # eq. (2.27)


# The thesis numbers the same arrival rows three times (horizontal, vertical upper and
# lower, at most once):
ARRIVAL_EQS = {
    "single": ("2.29", "2.30", "2.31", "2.32"),     # eq. (2.29), eq. (2.30), eq. (2.31), eq. (2.32)
    "first": ("3.1", "3.2", "3.3", None),           # eq. (3.1), eq. (3.2), eq. (3.3)
    "second": ("3.4", "3.5", "3.6", None),          # eq. (3.4), eq. (3.5), eq. (3.6)
    "contour": ("3.30", "3.32", "3.33", None),      # eq. (3.30), eq. (3.31), eq. (3.32), eq. (3.33)
}


def add_arrival(mb: ModelBuilder, name: str, pn: NDArray, pe: NDArray | None, pu: NDArray,
                goal: NDArray, timebin: NDArray, c: int, big_m: BigM,
                margin_h_ft: float = 0.0, margin_z_ft: float = 0.0, once: bool = True,
                eqs: str = "single") -> None:
    """TimeBin[t] = 1 only where the vehicle is at ``goal``: eqs. (2.29)-(2.32).

    eq. (2.29) horizontally (the polygon distance, or |w - goal_w| on the contour
    plane's one horizontal axis, ``pe`` None: eq. (3.30), eq. (3.31)), eq. (2.30)
    and eq. (2.31) vertically. Margins as eqs. (1.20)-(1.25). With ``once`` the
    binaries sum to at most one (eq. (2.32)); without, the caller adds its own
    logic (the stay variant). ``eqs`` names the thesis's numbering of the same
    rows: ``single`` (§2.4.2), ``first`` and ``second`` (eq. (3.1)-(3.6), §3.1),
    ``contour`` (eq. (3.30)-(3.33), §3.2.2).
    """
    e_h, e_up, e_lo, e_once = ARRIVAL_EQS[eqs]
    if pe is None:          # one horizontal axis: |w - goal_w| <= margin, two rows
        n = len(pn)
        for side, sign, eq in (("upper", 1.0, e_h), ("lower", -1.0, "3.31" if eqs == "contour" else e_h)):
            add_indicator_rows(mb, f"{name}-w-{side}", pn[:, None], np.full((n, 1), sign),
                               sign * goal[0] + margin_h_ft, big_m, on=(timebin,), eq=eq)
        for side, sign, eq in (("upper", 1.0, e_up), ("lower", -1.0, e_lo)):
            add_indicator_rows(mb, f"{name}-z-{side}", pu[:, None], np.full((n, 1), sign),
                               sign * goal[2] + margin_z_ft, big_m, on=(timebin,), eq=eq)
    else:
        cols, coefs = _projections(pn, pe, c)
        s, co = polygon(c)
        g = np.tile(goal[0] * s + goal[1] * co, len(pn))
        add_indicator_rows(mb, f"{name}-h", cols, -coefs, margin_h_ft - g, big_m,
                           on=(np.repeat(timebin, c),), eq=e_h)                  # eq. (2.29)
        pz, ones = pu[:, None], np.ones((len(pu), 1))
        add_indicator_rows(mb, f"{name}-z-upper", pz, -ones, margin_z_ft - goal[2], big_m,
                           on=(timebin,), eq=e_up)                               # eq. (2.30)
        add_indicator_rows(mb, f"{name}-z-lower", pz, ones, margin_z_ft + goal[2], big_m,
                           on=(timebin,), eq=e_lo)                               # eq. (2.31)
    if big_m.k is None and pe is not None:   # fast: no arrival where the box cannot reach
        lb, ub = mb.bounds()
        mh, mz = margin_h_ft + 1e-6, margin_z_ft + 1e-6
        out = ((goal[0] < lb[pn] - mh) | (goal[0] > ub[pn] + mh)
               | (goal[1] < lb[pe] - mh) | (goal[1] > ub[pe] + mh)
               | (goal[2] < lb[pu] - mz) | (goal[2] > ub[pu] + mz))
        mb.tighten_upper(timebin, np.where(out, 0.0, 1.0))
    if once:
        mb.rows(f"{name}-once", timebin[None, :], 1.0, -INF, 1.0, eq=e_once)    # eq. (2.32)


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


def add_corridor(mb: ModelBuilder, name: str, pos: tuple[NDArray, NDArray, NDArray],
                 normals: NDArray, offsets_ft: NDArray, slack: NDArray) -> None:
    """Steps 1..H inside the convex region n_k . p <= b_k of every half-space k (soft:
    n_k . p[t] - slack[t] <= b_k, ``slack`` >= 0 the step's worst excess). ``normals``
    (k, 2) bound (north, east); (k, 3) rows with an up coefficient bound (north, east, up)
    and are a floor: the ground a plan may not go under above roofs.

    Beyond the thesis, for a local waypoint chosen in sight: the region is free
    space around the sight line (``planner.free_region``), and a plan that swings
    wide to turn at speed, cannot stop before the obstacles past its goal, or
    descends early across a roof, may leave it. A convex region holds the
    straight way between two planned positions as well as the positions.
    """
    for tag, (cols, coefs, rhs) in _region_rows(pos, (normals, offsets_ft), slack):
        mb.rows(name + tag, cols, coefs, -INF, rhs)


def _region_rows(pos: tuple[NDArray, NDArray, NDArray], region: tuple[NDArray, NDArray],
                 slack: NDArray) -> list[tuple[str, tuple[NDArray, NDArray, NDArray]]]:
    """(tag, (cols, coefs, rhs)) of n_k . p[t] - slack[t] <= b_k for steps 1..H and every
    half-space k of ``region`` (half-space-major): the horizontal ones (tag ''), then
    those with an up coefficient (tag '-floor')."""
    raw = np.asarray(region[0], float)
    nrm = raw.reshape(-1, raw.shape[-1] if raw.ndim == 2 and raw.shape[-1] == 3 else 2)
    if nrm.shape[1] == 2:
        nrm = np.column_stack([nrm, np.zeros(len(nrm))])
    b = np.asarray(region[1], float).ravel()
    h = len(pos[0]) - 1
    out = []
    for tag, sel, axes in (("", nrm[:, 2] == 0, 2), ("-floor", nrm[:, 2] != 0, 3)):
        if not sel.any():
            continue
        n, k = nrm[sel], int(sel.sum())
        cols = np.tile(np.stack([*(p[1:] for p in pos[:axes]), slack[1:]], 1), (k, 1))
        coefs = np.column_stack([*(np.repeat(n[:, i], h) for i in range(axes)), -np.ones(h * k)])
        out.append((tag, (cols, coefs, np.repeat(b[sel], h))))
    return out


def add_corridor_chain(mb: ModelBuilder, name: str, pos: tuple[NDArray, NDArray, NDArray],
                       regions: list[tuple[NDArray, NDArray]], slack: NDArray, big_m: BigM,
                       start_stage: int) -> NDArray:
    """Steps 1..H inside ``regions[0]``, then ``regions[1]``, ... in order (each a convex
    region (normals, offsets), soft as :func:`add_corridor`), the way between two planned
    positions inside one of them: the union of free regions along a route that turns
    street corners. Returns the binaries w (N - 1, H + 1): w[j - 1, t] = 1 when the way
    from step t to t + 1 lies in region j or later (the stage s_t >= j).

    w never falls in t (w[j, t] <= w[j, t + 1]) and is nested in j (w[j + 1] <= w[j]),
    so the stage s_t never goes back. Position t lies in the region of s_{t-1} and in that
    of s_t: where the stage rises, the position is in both, and every way between two
    positions lies inside one convex region. The stage at step 0 is at most
    ``start_stage`` (the last region the start lies in). Two regions: a corner.
    """
    h, n = len(pos[0]) - 1, len(regions)
    w = mb.binary(f"{name}Bin", (n - 1, h + 1))
    if start_stage < n - 1:
        mb.rows(f"{name}-start", w[start_stage:, 0][:, None], 1.0, -INF, 0.0)
    mb.rows(f"{name}-order", np.stack([w[:, :-1].ravel(), w[:, 1:].ravel()], 1), [1.0, -1.0],
            -INF, 0.0)
    if n > 2:
        mb.rows(f"{name}-nest", np.stack([w[1:].ravel(), w[:-1].ravel()], 1), [1.0, -1.0],
                -INF, 0.0)
    steps = np.arange(1, h + 1)
    for j, region in enumerate(regions):
        for kind, (cols, coefs, rhs) in _region_rows(pos, region, slack):
            k = len(rhs) // h if h else 0
            if not k:
                continue
            # the stage of the way into position t (t - 1) and of the way out of it (t); in
            # the first region only the first matters (s_t = 0 implies s_{t-1} = 0), in the
            # last only the second
            for tag, at in (("in", steps - 1), ("out", steps)):
                if (j == 0 and tag == "out") or (j == n - 1 and tag == "in" and n > 1):
                    continue
                on = (np.tile(w[j - 1, at], k),) if j > 0 else ()
                off = (np.tile(w[j, at], k),) if j < n - 1 else ()
                add_indicator_rows(mb, f"{name}-{j}-{tag}{kind}", cols, coefs, rhs, big_m, on=on,
                                   off=off)
    return w


def corridor_excess(corridor: tuple[NDArray, NDArray], positions_ne: NDArray) -> NDArray:
    """Per position ((N, 2) or (N, 3)), how far it lies outside the corridor's worst
    half-space (0 inside), ft; a floor's (up coefficient) needs the positions' altitude."""
    raw = np.asarray(corridor[0], float)
    normals = raw.reshape(-1, 3 if raw.ndim == 2 and raw.shape[-1] == 3 else 2)
    offsets = np.asarray(corridor[1], float).ravel()
    pos = np.asarray(positions_ne, float)[:, :normals.shape[1]]
    return (pos @ normals.T - offsets).max(axis=1, initial=0.0)


def corridor_chain_excess(regions: list[tuple[NDArray, NDArray]], positions_ne: NDArray,
                          start_stage: int) -> tuple[NDArray, NDArray]:
    """(excess per step, w) of :func:`add_corridor_chain` for given positions (0..H): the
    stages (never falling, the first at most ``start_stage``) that leave the least excess
    in all, ft (dynamic programming over the steps)."""
    e = np.array([corridor_excess(r, positions_ne) for r in regions])       # (N, H + 1)
    n, h = len(regions), len(positions_ne) - 1
    inf = np.inf
    cost = np.where(np.arange(n) <= start_stage, 0.0, inf)                   # stage at step 0
    back = np.zeros((h + 1, n), int)
    for t in range(1, h + 1):
        new = np.full(n, inf)
        for j in range(n):                  # stage s_t = j, from s_{t-1} = i <= j
            c = cost[:j + 1] + np.maximum(e[:j + 1, t], e[j, t])
            i = int(np.argmin(c))
            new[j], back[t, j] = c[i], i
        cost = new
    stage = np.zeros(h + 1, int)
    stage[h] = int(np.argmin(cost))
    for t in range(h, 0, -1):
        stage[t - 1] = back[t, stage[t]]
    exc = np.zeros(h + 1)
    exc[1:] = np.maximum(e[stage[:-1], np.arange(1, h + 1)], e[stage[1:], np.arange(1, h + 1)])
    w = (stage[None, :] >= np.arange(1, n)[:, None]).astype(float)
    return exc, w
