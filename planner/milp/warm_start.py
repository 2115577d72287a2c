"""Warm starts: a full, feasible assignment of a formulation's variables from a plan's inputs.

Every formulation's hint starts here: the inputs are re-simulated from the new start state
(cut, with physical limits, so that each acceleration stays inside the hard limits), and
the vehicle's auxiliary variables (modes, CirBin, maxah, the soft-limit slacks) take the
values the constraints imply; each formulation then fills its own blocks
(``complete_single_goal``, ``complete_multi_waypoint``, ``complete_contour``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import polygon, polygon_norm
from .formulation import Formulation, Settings, hover_flags, input_bound, polygon_scale, speed_bounds


def complete_vehicle(veh: VehicleModel, s: Settings, f: Formulation, state0: NDArray,
                     inputs: NDArray, max_speed_h_fps: float | None
                     ) -> tuple[NDArray, NDArray, NDArray]:
    """The part of a warm start every formulation shares: (assignment with the vehicle's
    blocks filled, states, inputs as simulated), the inputs cut to what the model allows."""
    m = f.model
    x = np.zeros(m.n_vars)
    u = np.asarray(inputs, float)
    if s.derived_big_m:
        u = np.clip(u, -input_bound(veh, state0), input_bound(veh, state0))
    states, hov, u = simulate_hint(veh, state0, u, s)
    put_block(m, x, "state", states)
    put_block(m, x, "input", u)
    put_block(m, x, "uabs", np.abs(u))
    vmax = veh.max_speed_h_fps if max_speed_h_fps is None else max_speed_h_fps
    fill_vehicle_aux(veh, s, f, x, states, hov, vmax)
    return x, states, u


def arrival_bins(at: NDArray, stay: bool) -> NDArray:
    """TimeBin for the steps ``at`` the goal: the first one, or with ``stay`` every step
    from which the plan stays there to the end (eq. 1.19)."""
    tb = np.zeros(len(at))
    if stay:
        tb[np.flip(np.logical_and.accumulate(np.flip(at)))] = 1.0
    elif at.any():
        tb[int(np.argmax(at))] = 1.0
    return tb


def fill_vehicle_aux(veh: VehicleModel, s: Settings, f: Formulation, x: NDArray,
                     states: NDArray, hov: NDArray, vmax: float) -> None:
    """Mode binaries, CirBin, maxah and the soft-limit slacks implied by ``states``."""
    m = f.model
    ax, c = veh.axes, s.polygon_sides
    vn = states[:, ax]
    ve = states[:, ax + 1] if ax == 3 else np.zeros(len(states))
    an = states[:, 2 * ax]
    ae = states[:, 2 * ax + 1] if ax == 3 else np.zeros(len(states))
    vz, az = states[:, 2 * ax - 1], states[:, 3 * ax - 1]
    scale = polygon_scale(veh, s)
    hover_lim, cruise_lim = scale * veh.hover.max_accel_h_fps2, scale * veh.cruise.max_accel_h_fps2
    limit = np.full(len(states), max(hover_lim, cruise_lim))
    limit[0] = hover_lim if hov[0] else cruise_lim
    if "HovBin" in m.var_blocks:
        steps = np.arange(len(states)) if m.var_blocks["HovBin"][1][0] == len(states) \
            else np.array(f.moded_steps, dtype=int)
        # on the vlim boundary either mode is feasible: take cruise, whose limit is larger
        hs = hov[steps] & (polygon_norm(vn[steps], ve[steps], c) < veh.vlim_fps - 1e-6)
        if m.var_blocks["HovBin"][1][0] == len(states) and not np.array_equal(veh.hover.a, veh.cruise.a):
            hs = hov[steps]      # the modes also choose the dynamics: keep the simulated ones
        put_block(m, x, "HovBin", hs.astype(float))
        sn, cs = polygon(c)
        proj = np.multiply.outer(vn[steps], sn) + np.multiply.outer(ve[steps], cs)
        cir = np.ones(proj.shape)
        cir[np.arange(len(steps)), np.argmin(proj, axis=1)] = np.where(hs, 1.0, 0.0)
        put_block(m, x, "CirBin", cir)
        limit[steps] = np.where(hs, hover_lim, cruise_lim)
        put_block(m, x, "maxah", limit[steps])
    v_h, vz_lo, vz_hi = speed_bounds(veh, states[0], vmax, s)
    put_block(m, x, "vherr", np.maximum(polygon_norm(vn, ve, c) - scale * v_h, 0))
    put_block(m, x, "vzerr", np.maximum.reduce([vz - vz_hi, vz_lo - vz, np.zeros(len(vz))]))
    put_block(m, x, "aherr", np.maximum(polygon_norm(an, ae, c) - limit, 0))
    put_block(m, x, "azerr", np.maximum.reduce([az - veh.max_accel_z_fps2, veh.min_accel_z_fps2 - az,
                                           np.zeros(len(az))]))


def simulate_hint(veh: VehicleModel, x0: NDArray, u: NDArray, s: Settings
              ) -> tuple[NDArray, NDArray, NDArray]:
    """States, modes and inputs of a hint; with physical limits each input is cut so that
    the acceleration it leads to stays inside the hard limits (the hint stays feasible)."""
    c = s.polygon_sides
    xs = [np.asarray(x0, float)]
    flags, used = [], []
    for t in range(len(u)):
        hv = bool(hover_flags(veh, xs[-1][None], c)[0])
        flags.append(hv)
        ut = limit_input(veh, s, xs[-1], u[t], hv) if s.physical else u[t]
        used.append(ut)
        xs.append(veh.step(xs[-1], ut, hv))
    flags.append(bool(hover_flags(veh, xs[-1][None], c)[0]))
    return np.array(xs), np.array(flags), np.array(used).reshape(np.shape(u))


def limit_input(veh: VehicleModel, s: Settings, x: NDArray, u: NDArray, hover: bool) -> NDArray:
    """``u`` changed as little as the lag allows so that the next acceleration lies inside
    the hard limits: the vertical range; horizontally the polygon of the larger limit, and
    the hover limit where the next state is slower than vlim (where the MILP applies it).
    A feasible plan's inputs pass as they are."""
    ax, c = veh.axes, s.polygon_sides
    mode = veh.hover if hover else veh.cruise
    ka = slice(2 * ax, 3 * ax)
    alpha, beta = np.diag(mode.a)[ka], np.diag(mode.b[ka])
    scale = polygon_scale(veh, s)
    a_next = alpha * x[ka] + beta * u
    a_next[-1] = np.clip(a_next[-1], veh.min_accel_z_fps2, veh.max_accel_z_fps2)
    _cut_h(a_next, scale * max(veh.hover.max_accel_h_fps2, veh.cruise.max_accel_h_fps2), c)
    if veh.hover.max_accel_h_fps2 < veh.cruise.max_accel_h_fps2:
        nxt = veh.step(x, (a_next - alpha * x[ka]) / beta, hover)
        if _norm_h(nxt[ax:2 * ax], c) < veh.vlim_fps - 1e-6:
            _cut_h(a_next, scale * veh.hover.max_accel_h_fps2, c)
    return (a_next - alpha * x[ka]) / beta


def _norm_h(vec: NDArray, c: int) -> float:
    """The polygon norm of the horizontal part of a per-axis vector (the last axis is up)."""
    east = vec[1:2] if len(vec) == 3 else np.zeros(1)
    return float(polygon_norm(vec[:1], east, c)[0])


def _cut_h(a: NDArray, limit: float, c: int) -> None:
    """Scale the horizontal part of ``a`` (in place) into the polygon of radius ``limit``."""
    norm = _norm_h(a, c)
    if norm > limit:
        a[:-1] *= limit / norm * (1 - 1e-9)


def put_block(m, x: NDArray, name: str, values: NDArray) -> None:
    x[m.indices(name)] = values
