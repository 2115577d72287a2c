"""What every formulation shares: the built model, the vehicle blocks, bounds and hints.

``add_vehicle`` declares the state, input, mode and soft-limit variables and
composes the blocks of eqs. 2.1-2.23 (initial state, moded dynamics, mode
switching, speed and acceleration limits, input magnitudes) for any number
of axes (3 in space, 2 in the contour plane). The goal-specific parts
(arrival, distances, terrain) are added by each formulation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import (BigM, add_abs, add_initial_state, add_mode_switching, add_moded_dynamics,
                     add_moded_value, add_soft_polygon_limit, add_soft_range, polygon_norm)
from .lp import MilpModel, ModelBuilder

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


@dataclass(frozen=True)
class Settings:
    """Formulation options common to all: horizon, polygon, K and the fast switches."""

    horizon: int = 15
    polygon_sides: int = 16
    big_m: float = 10_000.0
    fast: bool = True


def input_bound(vehicle: VehicleModel, x0: NDArray) -> NDArray:
    """Per-axis bound on the commands that never binds at an optimum.

    With a_{t+1} = alpha a_t + (1 - alpha) u_t and the acceleration kept within
    A (its soft limit), |u| <= (A + alpha max(A, |a_0|)) / (1 - alpha); a 25 %
    margin covers the limit's polygon and the tiny violations that can pay off.
    """
    ax = vehicle.axes
    alpha = np.diag(vehicle.hover.a)[2 * ax:]
    alpha = np.maximum(alpha, np.diag(vehicle.cruise.a)[2 * ax:])
    a_lim = np.array([max(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)] * (ax - 1)
                     + [max(abs(vehicle.min_accel_z_fps2), vehicle.max_accel_z_fps2)])
    a0 = np.abs(x0[2 * ax:])
    return 1.25 * (a_lim + alpha * np.maximum(a_lim, a0)) / (1 - alpha)


def state_bounds(vehicle: VehicleModel, x0: NDArray, horizon: int, u_max: NDArray,
                 max_speed_h_fps: float | None = None, c: int = 16) -> tuple[NDArray, NDArray]:
    """(H+1, n) interval bounds of the states, for big-M values and the solver's presolve.

    Two boxes are intersected: the states reachable with |u| <= u_max in either
    mode (interval propagation), and a "never worth it" cap on speeds and
    accelerations: a soft limit costs 100 K (1000 K vertically) per unit of
    excess and step while the whole arrival term is worth at most K (H + 1), so
    an optimal plan exceeds a limit by less than (H + 1) / 100 beyond what its
    start forces (its speed and the lag of its acceleration). Positions then
    move at most the capped speed per step. The fast formulation's objective is
    checked against the as-written one in the tests.
    """
    ax = vehicle.axes
    n = 3 * ax
    lo, hi = [x0.astype(float)], [x0.astype(float)]
    cap_lo, cap_hi = _caps(vehicle, x0, horizon, max_speed_h_fps, c)
    for _ in range(horizon):
        cc, r = (lo[-1] + hi[-1]) / 2, (hi[-1] - lo[-1]) / 2
        nlo, nhi = np.full(n, np.inf), np.full(n, -np.inf)
        for mode in (vehicle.hover, vehicle.cruise):
            m = mode.a @ cc
            rr = np.abs(mode.a) @ r + np.abs(mode.b) @ u_max
            nlo, nhi = np.minimum(nlo, m - rr), np.maximum(nhi, m + rr)
        nlo[ax:], nhi[ax:] = np.maximum(nlo[ax:], cap_lo[ax:]), np.minimum(nhi[ax:], cap_hi[ax:])
        step = np.maximum(np.abs(cap_lo[ax:2 * ax]), np.abs(cap_hi[ax:2 * ax])) * vehicle.dt_s
        nlo[:ax] = np.maximum(nlo[:ax], lo[-1][:ax] - step)
        nhi[:ax] = np.minimum(nhi[:ax], hi[-1][:ax] + step)
        lo.append(nlo - 1e-6)
        hi.append(nhi + 1e-6)
    return np.array(lo), np.array(hi)


def _caps(vehicle: VehicleModel, x0: NDArray, horizon: int, vmax: float | None, c: int
          ) -> tuple[NDArray, NDArray]:
    """Per-component bounds on velocities and accelerations that an optimum respects."""
    ax = vehicle.axes
    slack_h, slack_z = (horizon + 1) / 100.0, (horizon + 1) / 1000.0
    tau = 1.0 / (1.0 - np.diag(vehicle.hover.a)[2 * ax:]).max()          # lag, in steps
    cosr = np.cos(np.pi / c)
    v0, a0 = x0[ax:2 * ax], x0[2 * ax:]
    a_h = max(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)
    a_lim_h = (max(a_h, float(np.linalg.norm(a0[:-1])) / cosr) + slack_h) / cosr
    v_h = vehicle.max_speed_h_fps if vmax is None else max(vmax, 0.0)
    v_lim_h = (max(v_h, float(np.linalg.norm(v0[:-1])) / cosr) + a_lim_h * tau + slack_h) / cosr
    lo, hi = np.full(3 * ax, -np.inf), np.full(3 * ax, np.inf)
    lo[ax:2 * ax - 1], hi[ax:2 * ax - 1] = -v_lim_h, v_lim_h
    lo[2 * ax:3 * ax - 1], hi[2 * ax:3 * ax - 1] = -a_lim_h, a_lim_h
    az_lo = min(vehicle.min_accel_z_fps2, a0[-1]) - slack_z
    az_hi = max(vehicle.max_accel_z_fps2, a0[-1]) + slack_z
    lo[3 * ax - 1], hi[3 * ax - 1] = az_lo, az_hi
    lo[2 * ax - 1] = min(vehicle.min_speed_z_fps, v0[-1]) + min(az_lo, 0) * tau - slack_z
    hi[2 * ax - 1] = max(vehicle.max_speed_z_fps, v0[-1]) + max(az_hi, 0) * tau + slack_z
    return lo, hi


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
    if s.fast:
        u_max = input_bound(vehicle, x0)
        lo, hi = state_bounds(vehicle, x0, h, u_max, max_speed_h_fps, s.polygon_sides)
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
    add_moded_dynamics(mb, state, inp, hov_all, vehicle.hover, vehicle.cruise, big_m)  # (2.2)-(2.5)
    vel_h = [state[:, ax + i] for i in range(ax - 1)]
    acc_h = [state[:, 2 * ax + i] for i in range(ax - 1)]
    vz, az = state[:, 2 * ax - 1], state[:, 3 * ax - 1]
    k = s.big_m
    vherr = mb.var("vherr", h + 1, 0.0)
    vzerr = mb.var("vzerr", h + 1, 0.0)
    aherr = mb.var("aherr", h + 1, 0.0)
    azerr = mb.var("azerr", h + 1, 0.0)
    free = np.setdiff1d(np.arange(h + 1), idx)
    if len(idx):
        cir = mb.binary("CirBin", (len(idx), s.polygon_sides))
        _add_mode_switch(mb, [v[idx] for v in vel_h], hov, cir, vehicle.vlim_fps,
                         s.polygon_sides, big_m)                                 # (2.7)-(2.9)
        maxah = mb.var("maxah", len(idx), 0.0, max(vehicle.hover.max_accel_h_fps2,
                                                   vehicle.cruise.max_accel_h_fps2))
        add_moded_value(mb, "maxah", maxah, hov, vehicle.hover.max_accel_h_fps2,
                        vehicle.cruise.max_accel_h_fps2, big_m)                  # (2.20)-(2.23)
        _add_limit(mb, "amax-h-moded", [a[idx] for a in acc_h], maxah, aherr[idx],
                   s.polygon_sides)                                              # (2.15)-(2.16)
    if len(free):
        _add_limit(mb, "amax-h", [a[free] for a in acc_h],
                   _free_accel_limit(vehicle, x0, free, s), aherr[free], s.polygon_sides)
    _add_limit(mb, "vmax-h", vel_h, max_speed_h_fps, vherr, s.polygon_sides)     # (2.10)-(2.11)
    add_soft_range(mb, "vmax-z", vz, vehicle.min_speed_z_fps, vehicle.max_speed_z_fps, vzerr)  # (2.12)-(2.14)
    add_soft_range(mb, "amax-z", az, vehicle.min_accel_z_fps2, vehicle.max_accel_z_fps2, azerr)  # (2.17)-(2.19)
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


def _add_limit(mb, name, comps, limit, slack, c) -> None:
    add_soft_polygon_limit(mb, name, comps[0], _east(mb, comps), limit, slack, c)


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
