"""Single-goal formulation, thesis §2.4.2, eqs. 2.1-2.33 (and the stay variant, eq. 1.19).

minimize   sum_t K (H + 1 - t) (1 - TimeBin[t])          minimum-time arrival
         + sum_t XYerr[t] + 10 sum_t Zerr[t]               distance to the goal
         + 100 K vherr + 1000 K vzerr + 100 K aherr + 1000 K azerr   soft limits
         + 0.001 sum |input|                                energy        eq. (2.33)
subject to eqs. 2.1-2.23 (``formulation.add_vehicle``), 2.24-2.28 (distances)
and 2.29-2.32 (arrival). With ``stay`` the arrival binaries are cumulative
(eq. 1.19): once at the goal the vehicle stays within the margins, which
ends the plan at rest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..vehicle import VehicleModel
from .blocks import (
    add_arrival,
    add_corridor,
    add_corridor_chain,
    add_distance,
    add_input_rate,
    add_stay,
    corridor_chain_excess,
    corridor_excess,
    polygon,
    polygon_norm,
)
from .formulation import (
    Formulation,
    Settings,
    add_vehicle,
    finish_build,
    hover_flags,
    input_bound,
    polygon_scale,
    speed_bounds,
    start_build,
)
from .plan import Plan, extract
from .solve import solve_model


@dataclass(frozen=True)
class SingleGoal:
    """A single-goal problem: start state, goal, the step's speed bound, arrival margins."""

    vehicle: VehicleModel
    state0: NDArray
    goal_ft: NDArray
    max_speed_h_fps: float | None = None
    margin_h_ft: float = 0.0
    margin_z_ft: float = 0.0
    stay: bool = False
    input_rate_weight: float = 0.0
    prev_input: NDArray | None = None
    # half-spaces n . (north, east) <= b, (n, b); (k, 3) normals with a floor: n . (n, e, up) <= b
    corridor: tuple[NDArray, NDArray] | None = None
    # the regions the plan may turn into from ``corridor``, in order (street corners)
    corridor_after: tuple[tuple[NDArray, NDArray], ...] | None = None

    def turn_regions(self) -> tuple[list[tuple[NDArray, NDArray]], int]:
        """(regions in order, the last the start lies in) of a plan that turns from
        ``corridor`` into each of ``corridor_after`` (no ``corridor``: the whole plane
        first)."""
        assert self.corridor_after
        first = self.corridor if self.corridor is not None else (np.zeros((0, 2)), np.zeros(0))
        regions = [first, *self.corridor_after]
        start = np.asarray(self.state0, float)[None, :3]
        inside = [j for j in range(1, len(regions)) if corridor_excess(regions[j], start)[0] <= 1e-6]
        return regions, max(inside, default=0)


CORRIDOR_WEIGHT = 100.0         # x K per ft outside the corridor, as a speed excess (eq. 2.33)


def build_single_goal(p: SingleGoal, s: Settings = Settings(), extra=None,
                      name: str = "single_goal", lazy_steps: tuple[int, ...] | None = None
                      ) -> Formulation:
    """Eqs. 2.1-2.33; ``extra(mb, vehicle_vars, big_m, settings)`` may add rows (the baseline).

    ``lazy_steps``: the steps that carry mode binaries in the fast build when
    only the acceleration limits depend on the mode (see ``solve_single_goal``).
    """
    b = start_build(s)
    mb, big_m = b.mb, b.big_m
    vmax = p.vehicle.max_speed_h_fps if p.max_speed_h_fps is None else p.max_speed_h_fps
    v = add_vehicle(mb, p.vehicle, np.asarray(p.state0, float), vmax, s, big_m, lazy_steps)
    h, c = s.horizon, s.polygon_sides
    pn, pe, pu = v.state[:, 0], v.state[:, 1], v.state[:, 2]
    xyerr = mb.var("XYerr", h + 1, 0.0)                                         # eq. (2.25)
    zerr = mb.var("Zerr", h + 1, 0.0)                                           # eq. (2.28)
    add_distance(mb, "dist", pn, pe, pu, p.goal_ft, xyerr, zerr, c)              # eqs. 2.24-2.28
    timebin = mb.binary("TimeBin", h + 1)
    add_arrival(mb, "arrive", pn, pe, pu, p.goal_ft, timebin, c, big_m,
                p.margin_h_ft, p.margin_z_ft, once=not p.stay)                   # eqs. 2.29-2.32
    if p.stay:
        add_stay(mb, "stay", timebin)                                            # eq. (1.19)
    if p.input_rate_weight > 0 and p.prev_input is not None:
        du = mb.var("durate", v.input.shape, 0.0)
        add_input_rate(mb, "durate", v.input, np.asarray(p.prev_input, float), du)
        mb.minimize(du, p.input_rate_weight)
    if p.corridor_after:
        crerr = mb.var("crerr", h + 1, 0.0)
        regions, start_stage = p.turn_regions()
        add_corridor_chain(mb, "turn", (pn, pe, pu), regions, crerr, big_m, start_stage)
        mb.minimize(crerr[1:], CORRIDOR_WEIGHT * s.big_m)
    elif p.corridor is not None:
        crerr = mb.var("crerr", h + 1, 0.0)
        add_corridor(mb, "corridor", (pn, pe, pu), *p.corridor, crerr)
        mb.minimize(crerr[1:], CORRIDOR_WEIGHT * s.big_m)
    if extra is not None:
        extra(mb, v, big_m, s)
    mb.minimize(xyerr, 1.0)                                                      # eq. (2.33)
    mb.minimize(zerr, 10.0)                                                      # eq. (2.33)
    return finish_build(b, name, timebin, p.vehicle, p.state0, v.moded_steps)


def complete_single_goal(p: SingleGoal, s: Settings, f: Formulation, inputs: NDArray) -> NDArray:
    """A full, feasible assignment of ``f``'s variables for the given inputs (a warm start).

    The states are simulated from ``p.state0`` in the modes the MILP would
    choose; every auxiliary variable takes the value the constraints imply.
    """
    m = f.model
    x, states, u = complete_vehicle(p.vehicle, s, f, p.state0, inputs, p.max_speed_h_fps)
    if "durate" in m.var_blocks and p.prev_input is not None:
        put_block(m, x, "durate", np.abs(np.diff(np.vstack([p.prev_input, u]), axis=0)))
    c = s.polygon_sides
    d_h = np.maximum(polygon_norm(p.goal_ft[0] - states[:, 0], p.goal_ft[1] - states[:, 1], c), 0)
    d_z = np.abs(p.goal_ft[2] - states[:, 2])
    put_block(m, x, "XYerr", d_h)
    put_block(m, x, "Zerr", d_z)
    if "turnBin" in m.var_blocks and p.corridor_after:
        regions, start_stage = p.turn_regions()
        exc, w = corridor_chain_excess(regions, states[:, :3], start_stage)
        put_block(m, x, "crerr", exc + 1e-9)
        put_block(m, x, "turnBin", w)
    elif "crerr" in m.var_blocks and p.corridor is not None:
        put_block(m, x, "crerr", corridor_excess(p.corridor, states[:, :3]) + 1e-9)
    # within the solvers' feasibility tolerance: the re-simulated states of a plan that
    # arrives may sit 1e-7 ft off the goal
    at = (d_h <= p.margin_h_ft + 1e-6) & (d_z <= p.margin_z_ft + 1e-6)
    put_block(m, x, "TimeBin", arrival_bins(at, p.stay))
    return x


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


def solve_single_goal(p: SingleGoal, s: Settings, options, hint_inputs: NDArray | None = None
                      ) -> Plan:
    """Build, solve and extract; with mode-dependent limits alone, by a search over the
    arrival step (exact: :mod:`.lazy_modes`).

    When hover and cruise share (A, B) but not their acceleration limits, the
    mode binaries matter only at steps where the plan is slow, and
    :func:`.lazy_modes.solve_by_arrival` adds them only there. Otherwise one
    model, warm-started from ``hint_inputs``.
    """
    lazy = s.fast and not p.vehicle.modes_coincide and np.array_equal(
        p.vehicle.hover.a, p.vehicle.cruise.a) and np.array_equal(p.vehicle.hover.b,
                                                                  p.vehicle.cruise.b)
    if lazy:
        from .lazy_modes import solve_by_arrival

        return solve_by_arrival(p, s, options, hint_inputs)
    f = build_single_goal(p, s)
    hint = complete_single_goal(p, s, f, hint_inputs) if hint_inputs is not None else None
    r = solve_model(f.model, options, hint)
    return replace(extract(f, r), solve_time_s=r.wall_time_s, build_time_s=f.build_time_s,
                   iterations=1)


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
