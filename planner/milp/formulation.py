"""What every formulation shares: the built model, the vehicle blocks, bounds and hints.

``add_vehicle`` declares the state, input, mode and soft-limit variables and
composes the blocks of eqs. 2.1-2.23 (initial state, moded dynamics, mode
switching, speed and acceleration limits, input magnitudes) for any number
of axes (3 in space, 2 in the contour plane). The goal-specific parts
(arrival, distances, terrain) are added by each formulation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ...missions.names import Limits
from ...missions.params import MilpParams
from ..vehicle import VehicleModel
from .blocks import (
    BigM,
    add_abs,
    add_initial_state,
    add_mode_switching,
    add_moded_dynamics,
    add_moded_value,
    add_soft_polygon_limit,
    add_soft_range,
    polygon_norm,
)
from .lp import MilpModel, ModelBuilder
from .scip_tuning import primal_heuristics, scip_settings

INPUT_WEIGHT = 0.001            # eq. (2.33): minimal-energy term
WEIGHTS = {"vherr": 100.0, "vzerr": 1000.0, "aherr": 100.0, "azerr": 1000.0}  # x K, eq. (2.33)


@dataclass(frozen=True)
class Formulation:
    """A built model and what is needed to read it back.

    ``scale`` multiplies the thesis's objective in the model (the fast build
    divides it by K so that the solver's tolerances act on O(1) numbers).
    """

    name: str
    model: MilpModel
    scale: float
    horizon: int
    fast: bool
    build_time_s: float = 0.0
    vehicle: VehicleModel | None = None
    state0: NDArray | None = None
    moded_steps: tuple[int, ...] = ()




_MILP = MilpParams()      # the defaults, defined once in missions/params.py


@dataclass(frozen=True)
class Settings:
    """Formulation options common to all: horizon, polygon, K, the limits and the fast switches.

    ``limits``: ``physical`` (default) keeps every plan inside the vehicle's limits:
    horizontal and vertical accelerations are hard from step 1 on (step 0 is the
    start state), the horizontal polygons are drawn inside the limit circles, and
    the speed bounds stay soft but never fall faster than the vehicle can brake
    (:func:`speed_bounds`). ``thesis``: every limit soft, polygons around the
    circles, a constant bound over the horizon, as eqs. 2.10-2.19 are written
    (the fast build then keeps the thesis's K: without hard limits no box on
    the states is valid for every weight).
    """

    horizon: int = _MILP.horizon_steps
    polygon_sides: int = _MILP.polygon_sides
    big_m: float = _MILP.big_m
    fast: bool = True
    limits: Limits = _MILP.limits

    def __post_init__(self) -> None:
        object.__setattr__(self, "limits", Limits(self.limits))     # a ValueError names the choices

    @classmethod
    def from_params(cls, milp: MilpParams) -> Settings:
        """The settings of a parameter set's ``milp`` section (the fast build)."""
        return cls(milp.horizon_steps, milp.polygon_sides, milp.big_m, True, milp.limits)

    @property
    def physical(self) -> bool:
        return self.limits == Limits.PHYSICAL

    @property
    def derived_big_m(self) -> bool:
        """Big-M per row from variable bounds: fast, and only where the bounds are exact."""
        return self.fast and self.physical


def input_bound(vehicle: VehicleModel, x0: NDArray) -> NDArray:
    """Per-axis bound on the commands implied by the hard acceleration limits (exact).

    With a_{t+1} = alpha a_t + (1 - alpha) u_t, |a_{t+1}| <= A (every component of
    a vector inside the inscribed polygon) and |a_t| <= max(A, |a_0|):
    |u_t| <= (A + alpha max(A, |a_0|)) / (1 - alpha); the largest alpha of the two
    modes gives the bound of both.
    """
    ax = vehicle.axes
    alpha = np.maximum(np.diag(vehicle.hover.a)[2 * ax:], np.diag(vehicle.cruise.a)[2 * ax:])
    a_lim = _accel_box(vehicle)
    a0 = np.abs(x0[2 * ax:])
    return (a_lim + alpha * np.maximum(a_lim, a0)) / (1 - alpha) * (1 + 1e-9) + 1e-9


def _accel_box(vehicle: VehicleModel) -> NDArray:
    """Per-axis bound on |acceleration| under the hard limits (horizontal: the circle)."""
    ax = vehicle.axes
    a_h = max(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)
    return np.array([a_h] * (ax - 1) + [max(abs(vehicle.min_accel_z_fps2), vehicle.max_accel_z_fps2)])


def polygon_scale(vehicle: VehicleModel, s: Settings) -> float:
    """Factor on horizontal limits so that the C-gon lies inside the limit circle.

    Physical limits: cos(pi / C) (the polygon's vertices on the circle); the
    contour plane's one horizontal axis needs none (the norm of (v, 0) is |v|).
    """
    if not s.physical or vehicle.axes == 2:
        return 1.0
    return float(np.cos(np.pi / s.polygon_sides))


def braking_speeds(vehicle: VehicleModel, x0: NDArray, horizon: int) -> tuple[NDArray, NDArray, NDArray]:
    """The slowest speeds reachable at steps 0..H by braking at the hard limits.

    Horizontal: the speed |v_h| when the acceleration along -v is driven to the
    limit from step 1 on (exact discrete lag; floored at 0). Vertical: the
    lowest and the highest vertical speed reachable at each step (the
    acceleration driven to its lower or upper limit). A speed bound below these asks
    for more braking than the vehicle has (thesis §2.4.1 reads its table at each
    step without regard to the speed the vehicle already has).
    """
    ax = vehicle.axes
    vh = x0[ax:2 * ax - 1]
    speed = float(np.linalg.norm(vh))
    a_par = float(x0[2 * ax:3 * ax - 1] @ vh / speed) if speed > 0 else 0.0
    a_h = min(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)
    # an estimated disturbance's push along the velocity (signed: a headwind helps the
    # braking); across it, it can only raise the speed, which this lower estimate leaves out
    push = float(vehicle.push_h_fps2 @ vh / speed) * vehicle.dt_s if speed > 0 else 0.0
    h = np.maximum(_brake(vehicle, ax, 0, speed, a_par, -a_h, horizon, push), 0.0)
    h = np.minimum.accumulate(h) if speed > 0 else h
    vz0, az0 = float(x0[2 * ax - 1]), float(x0[3 * ax - 1])
    lowest = _brake(vehicle, 2 * ax - 1, ax - 1, vz0, az0, vehicle.min_accel_z_fps2, horizon)
    highest = _brake(vehicle, 2 * ax - 1, ax - 1, vz0, az0, vehicle.max_accel_z_fps2, horizon)
    return h, lowest, highest


def _brake(vehicle: VehicleModel, kv: int, ku: int, v: float, a: float, target_a: float,
           horizon: int, push_fps: float = 0.0) -> NDArray:
    """Speeds at steps 0..H of one axis (velocity index ``kv``, input ``ku``) whose
    acceleration is driven to ``target_a`` from step 1 on (exact discrete lag, hover mode),
    plus ``push_fps`` a step (an estimated disturbance's push along the velocity)."""
    m = vehicle.hover
    ka = kv + vehicle.axes
    c_va, c_vu, alpha, beta = m.a[kv, ka], m.b[kv, ku], m.a[ka, ka], m.b[ka, ku]
    out = [v]
    for _ in range(horizon):
        u = (target_a - alpha * a) / beta
        v, a = v + c_va * a + c_vu * u + push_fps, target_a
        out.append(v)
    return np.array(out)


def speed_bounds(vehicle: VehicleModel, x0: NDArray, vmax: float, s: Settings
                 ) -> tuple[NDArray, NDArray, NDArray]:
    """(H+1) horizontal bound, vertical low and high bounds over the horizon.

    Physical limits: the step's bound, raised where braking at the limits cannot
    reach it yet (so that a plan never pays for speed it cannot lose, and never
    trades acceleration against speed); thesis: the constant bounds.
    """
    h = s.horizon
    lo, hi = vehicle.min_speed_z_fps, vehicle.max_speed_z_fps
    if not s.physical:
        return np.full(h + 1, vmax), np.full(h + 1, lo), np.full(h + 1, hi)
    brake_h, lowest_z, highest_z = braking_speeds(vehicle, np.asarray(x0, float), h)
    scale = polygon_scale(vehicle, s)
    # the row is polygon(v) <= scale * bound; polygon(v) <= |v|: bound >= |v| / scale suffices
    v_h = np.maximum(vmax, brake_h / scale + 1e-6)
    # a range the vertical speed cannot reach yet moves to what it can reach
    v_hi = np.maximum(hi, lowest_z + 1e-6)
    v_lo = np.minimum(lo, highest_z - 1e-6)
    return v_h, v_lo, v_hi


def state_bounds(vehicle: VehicleModel, x0: NDArray, horizon: int, u_max: NDArray
                 ) -> tuple[NDArray, NDArray]:
    """(H+1, n) interval bounds of the states under the hard limits, for big-M values.

    Valid for any weights and any start state: the accelerations of steps 1..H
    lie in the hard limits' box; over one step each acceleration component moves
    monotonically from a_t to a_{t+1} (first-order lag, constant command), so a
    velocity changes by at most max(|a_t|, |a_{t+1}|) dt; everything else is
    interval propagation through both modes with |u| <= u_max (an estimated
    disturbance's drift added to both).
    """
    ax = vehicle.axes
    n = 3 * ax
    a_box = _accel_box(vehicle)
    a_lo, a_hi = -a_box, a_box.copy()
    a_lo[-1], a_hi[-1] = vehicle.min_accel_z_fps2, vehicle.max_accel_z_fps2
    lo, hi = [x0.astype(float)], [x0.astype(float)]
    drift = np.zeros(n) if vehicle.drift is None else vehicle.drift
    acc = slice(2 * ax, 3 * ax)
    vel = slice(ax, 2 * ax)
    for _ in range(horizon):
        cc, r = (lo[-1] + hi[-1]) / 2, (hi[-1] - lo[-1]) / 2
        nlo, nhi = np.full(n, np.inf), np.full(n, -np.inf)
        for mode in (vehicle.hover, vehicle.cruise):
            m = mode.a @ cc + drift
            rr = np.abs(mode.a) @ r + np.abs(mode.b) @ u_max
            nlo, nhi = np.minimum(nlo, m - rr), np.maximum(nhi, m + rr)
        nlo[acc], nhi[acc] = np.maximum(nlo[acc], a_lo), np.minimum(nhi[acc], a_hi)
        a_step = np.maximum(np.maximum(np.abs(lo[-1][acc]), np.abs(hi[-1][acc])), a_box)
        nlo[vel] = np.maximum(nlo[vel], lo[-1][vel] - a_step * vehicle.dt_s + drift[vel])
        nhi[vel] = np.minimum(nhi[vel], hi[-1][vel] + a_step * vehicle.dt_s + drift[vel])
        lo.append(nlo - 1e-6)
        hi.append(nhi + 1e-6)
    return np.array(lo), np.array(hi)


@dataclass(frozen=True)
class VehicleVars:
    state: NDArray
    input: NDArray
    hov: NDArray | None
    uabs: NDArray
    moded_steps: tuple[int, ...] = ()


def moded_steps_for(vehicle: VehicleModel, s: Settings, lazy_steps: tuple[int, ...] | None
                    ) -> tuple[tuple[int, ...], bool]:
    """(steps that carry HovBin, whether the dynamics themselves depend on the mode).

    As written every step has its binaries. The fast build drops them when the
    modes coincide, and at step 0 (whose mode the start state fixes) when only
    the acceleration limits differ; then ``lazy_steps`` (default: all others)
    keep them and the remaining steps are bounded by the larger limit, a
    relaxation that ``solve_single_goal`` tightens until its plan is feasible
    for the full model (and therefore optimal).
    """
    h = s.horizon
    same_pair = (np.array_equal(vehicle.hover.a, vehicle.cruise.a)
                 and np.array_equal(vehicle.hover.b, vehicle.cruise.b))
    if not s.fast or not same_pair:
        return tuple(range(h + 1)), not same_pair or not s.fast
    if vehicle.modes_coincide:
        return (), False
    if lazy_steps is None:
        return tuple(range(1, h + 1)), False
    return tuple(sorted(set(lazy_steps) - {0})), False


def add_vehicle(mb: ModelBuilder, vehicle: VehicleModel, x0: NDArray, max_speed_h_fps: float,
                s: Settings, big_m: BigM, lazy_steps: tuple[int, ...] | None = None
                ) -> VehicleVars:
    """Variables and rows of eqs. 2.1-2.23 plus |input| (objective weights included)."""
    h, ax, n = s.horizon, vehicle.axes, vehicle.n_states
    if s.derived_big_m:
        u_max = input_bound(vehicle, x0)
        lo, hi = state_bounds(vehicle, x0, h, u_max)
        state = mb.var("state", (h + 1, n), lo, hi)
        inp = mb.var("input", (h, ax), -u_max, u_max)
    else:
        state = mb.var("state", (h + 1, n))
        inp = mb.var("input", (h, ax))
    steps, moded_dynamics = moded_steps_for(vehicle, s, lazy_steps)
    idx = np.array(steps, dtype=int)
    hov_all = mb.binary("HovBin", h + 1) if moded_dynamics else None
    hov = hov_all if hov_all is not None else (mb.binary("HovBin", len(idx)) if len(idx) else None)
    add_initial_state(mb, state, x0)                                             # eq. (2.1)
    add_moded_dynamics(mb, state, inp, hov_all, vehicle.hover, vehicle.cruise, big_m,
                       vehicle.drift)
    vel_h = [state[:, ax + i] for i in range(ax - 1)]
    acc_h = [state[:, 2 * ax + i] for i in range(ax - 1)]
    vz, az = state[:, 2 * ax - 1], state[:, 3 * ax - 1]
    k = s.big_m
    vherr = mb.var("vherr", h + 1, 0.0)                                           # eq. (2.11)
    vzerr = mb.var("vzerr", h + 1, 0.0)                                           # eq. (2.14)
    # physical limits: no acceleration slack after the start state (hard limits)
    a_slack_ub = np.r_[np.inf, np.zeros(h)] if s.physical else np.inf
    aherr = mb.var("aherr", h + 1, 0.0, a_slack_ub)                              # eq. (2.16)
    azerr = mb.var("azerr", h + 1, 0.0, a_slack_ub)                              # eq. (2.19)
    scale = polygon_scale(vehicle, s)
    v_h, vz_lo, vz_hi = speed_bounds(vehicle, x0, max_speed_h_fps, s)
    free = np.setdiff1d(np.arange(h + 1), idx)
    if len(idx) and hov is not None:
        cir = mb.binary("CirBin", (len(idx), s.polygon_sides))
        _add_mode_switch(mb, [v[idx] for v in vel_h], hov, cir, vehicle.vlim_fps,
                         s.polygon_sides, big_m)                                 # eqs. 2.7-2.9
        maxah = mb.var("maxah", len(idx), 0.0, scale * max(vehicle.hover.max_accel_h_fps2,
                                                           vehicle.cruise.max_accel_h_fps2))
        add_moded_value(mb, "maxah", maxah, hov, scale * vehicle.hover.max_accel_h_fps2,
                        scale * vehicle.cruise.max_accel_h_fps2, big_m)          # eqs. 2.20-2.23
        _add_limit(mb, "amax-h-moded", [a[idx] for a in acc_h], maxah, aherr[idx],
                   s.polygon_sides, "2.15")                                      # eq. (2.15)
    if len(free):
        _add_limit(mb, "amax-h", [a[free] for a in acc_h],
                   scale * _free_accel_limit(vehicle, x0, free, s), aherr[free], s.polygon_sides,
                   "2.15")
    _add_limit(mb, "vmax-h", vel_h, scale * v_h, vherr, s.polygon_sides, "2.10")  # eq. (2.10)
    add_soft_range(mb, "vmax-z", vz, vz_lo, vz_hi, vzerr, ("2.12", "2.13"))      # eq. (2.12), eq. (2.13)
    add_soft_range(mb, "amax-z", az, vehicle.min_accel_z_fps2, vehicle.max_accel_z_fps2, azerr,
                   ("2.17", "2.18"))                                             # eq. (2.17), eq. (2.18)
    for name, var in (("vherr", vherr), ("vzerr", vzerr), ("aherr", aherr), ("azerr", azerr)):
        mb.minimize(var, WEIGHTS[name] * k)                                      # eq. (2.33)
    uabs = mb.var("uabs", (h, ax), 0.0)
    add_abs(mb, "uabs", inp, uabs)
    mb.minimize(uabs, INPUT_WEIGHT)                                              # eq. (2.33)
    return VehicleVars(state, inp, hov, uabs, tuple(int(i) for i in idx))


def _free_accel_limit(vehicle: VehicleModel, x0: NDArray, steps: NDArray, s: Settings) -> NDArray:
    """Horizontal acceleration limit at steps without mode binaries.

    Step 0's mode is known from the start state; elsewhere the larger limit
    (the relaxation of the lazy fast build; with coinciding modes, the limit).
    """
    hover, cruise = vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2
    lim = np.full(len(steps), max(hover, cruise))
    start_hover = bool(hover_flags(vehicle, x0[None], s.polygon_sides)[0])
    lim[steps == 0] = hover if start_hover else cruise
    return lim


def _east(mb: ModelBuilder, comps: list[NDArray]) -> NDArray:
    """The east components, or a fixed zero for the one horizontal axis of the contour
    plane (the polygon norm of (v, 0) is |v| when C is a multiple of 4, thesis §3.2.2)."""
    return comps[1] if len(comps) == 2 else np.full_like(comps[0], _zero_column(mb))


def _add_mode_switch(mb, vel_h, hov, cir, vlim, c, big_m) -> None:
    add_mode_switching(mb, vel_h[0], _east(mb, vel_h), hov, cir, vlim, c, big_m)  # (2.7)-(2.9)


def _add_limit(mb, name, comps, limit, slack, c, eq) -> None:
    add_soft_polygon_limit(mb, name, comps[0], _east(mb, comps), limit, slack, c, eq)


def _zero_column(mb: ModelBuilder) -> int:
    """A variable fixed at 0, standing for the missing east axis of the contour plane."""
    if "zero" not in mb._vars:
        return int(mb.var("zero", (), 0.0, 0.0))
    return int(mb._vars["zero"][0])


def hover_flags(vehicle: VehicleModel, states: NDArray, c: int) -> NDArray:
    """HovBin as the MILP defines it: polygon norm of the horizontal speed <= vlim."""
    ax = vehicle.axes
    vn = states[:, ax]
    ve = states[:, ax + 1] if ax == 3 else np.zeros(len(states))
    return polygon_norm(vn, ve, c) <= vehicle.vlim_fps


def arrival_weights(h: int, k: float) -> NDArray:
    """K (H + 1 - t) for t = 0..H (eq. 2.33)."""
    return k * (h + 1 - np.arange(h + 1))


def scaled(mb: ModelBuilder, scale: float) -> MilpModel:
    """The frozen model with its objective multiplied by ``scale``."""
    model = mb.freeze()
    if scale == 1.0:
        return model
    return replace(model, c=model.c * scale, offset=model.offset * scale)


@dataclass
class Build:
    """A formulation being built: the model, its big-M policy and the build clock.

    Every formulation is :func:`start_build` -> its blocks -> :func:`finish_build`.
    """

    mb: ModelBuilder
    big_m: BigM
    settings: Settings
    t0: float


def start_build(s: Settings) -> Build:
    """A new model; big-M per row from the bounds (fast, physical limits) or the thesis's K."""
    mb = ModelBuilder()
    return Build(mb, BigM(mb, None if s.derived_big_m else s.big_m), s, time.perf_counter())


def finish_build(b: Build, name: str, timebin: NDArray, vehicle: VehicleModel, state0: NDArray,
                 moded_steps: tuple[int, ...] = ()) -> Formulation:
    """Add the minimum-time term sum_t K (H + 1 - t) (1 - TimeBin[t]) of eq. (2.33)
    (also the first term of eq. (3.21) and eq. (3.47)) and freeze the model; the fast
    build divides the objective by K."""
    s, mb = b.settings, b.mb
    w = arrival_weights(s.horizon, s.big_m)
    mb.offset += float(w.sum())
    mb.minimize(timebin, -w)
    scale = 1.0 / s.big_m if s.fast else 1.0
    model = replace(scaled(mb, scale), primal_heuristics=primal_heuristics(name, s),
                    scip_settings=scip_settings(name, s))
    return Formulation(name, model, scale, s.horizon, s.fast,
                       time.perf_counter() - b.t0, vehicle, np.asarray(state0, float), moded_steps)
