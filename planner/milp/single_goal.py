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
    polygon_norm,
)
from .formulation import (
    Formulation,
    Settings,
    add_vehicle,
    finish_build,
    start_build,
)
from .plan import Plan, extract
from .solve import solve_model
from .warm_start import arrival_bins, complete_vehicle, put_block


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
