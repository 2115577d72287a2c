"""The closed-loop simulation of a whole mission (thesis §4.3.2): a generator of records.

Every ``step_s`` (1 s) at time t, on the measured truth state x(t):

1. scripted events due at t are applied (new obstacles drop the CTG maps
   whose window they touch);
2. the sequencer moves on (arrivals, landing stages, touchdown);
3. the state at t + dt is predicted from x(t) and the command being flown,
   because the new commands can only apply once the solve is done;
4. the step's task is solved from that predicted state; its first command is
   flown from t + dt. A failure (solver status, no CTG route, an injected
   fault) falls back on the rest of the last good plan, then on braking to
   hover; ``max_consecutive_failures`` in a row abort the mission;
5. the truth is integrated over [t, t + dt] in ``substep_s`` steps with wind
   and gusts; every sample goes through the safety monitor.

Nothing here reads files or writes logs: the caller consumes the records.
Results do not depend on the machine: single-threaded solves with a node
limit; the wall-clock limit is only a safety net (a solve that hits it is
marked, its message says so).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ..missions.errors import CtgplanError
from ..missions.params import Params
from ..terrain.world import World
from .ctg_cache import CtgCache
from .events import apply_event
from .guidance import ContourTask, GoTask, StepPlan, Task, ThroughTask, solve_task
from .lower_bound import mission_leg_bound
from .milp.formulation import Settings
from .milp.plan import Plan
from .milp.solve import SolverOptions
from .monitor import clearances, incursions
from .records import (
    EventRecord,
    IncursionRecord,
    LegRecord,
    MapRecord,
    Outcome,
    Record,
    Samples,
    SolveRecord,
    StepRecord,
    TransitionRecord,
)
from .sequencer import NoTask, Sequencer
from .truth import TruthModel, Wind
from .vehicle import VehicleModel

GROUND_CONTACT_FT = 0.5      # below the ground by more than this: a terrain incursion
BRAKE_TIME_S = 2.0           # the hover fallback commands -v / BRAKE_TIME_S


class _Models:
    """Vehicle models, solver settings and options of one parameter set."""

    def __init__(self, p: Params) -> None:
        self.params = p
        self.vehicle = VehicleModel.from_params(p.vehicle, p.milp)
        self.vehicle2 = VehicleModel.from_params(p.vehicle, p.milp, axes=2)
        self.truth = TruthModel.from_params(p)
        m = p.milp
        self.settings = Settings(m.horizon_steps, m.polygon_sides, m.big_m, True, m.limits)
        self.options = SolverOptions(m.solver, m.time_limit_s, m.node_limit, m.relative_gap,
                                     m.absolute_gap, m.threads, 0)


def initial_state(world: World) -> NDArray:
    x = np.zeros(9)
    x[:3] = world.position_ft(world.mission.start)
    return x


class Flight:
    """A mission being flown: iterate :meth:`records`; ``world`` is the current world
    (after the events applied so far), for whoever draws it."""

    def __init__(self, world: World, seed: int = 0, cache: CtgCache | None = None) -> None:
        self.world, self.seed, self.cache = world, seed, cache

    def records(self) -> Iterator[Record]:
        yield from fly(self.world, self.seed, self, self.cache)


def fly(world: World, seed: int = 0, flight: Flight | None = None,
        cache: CtgCache | None = None) -> Iterator[Record]:
    """Fly ``world.mission`` in closed loop; yields records and ends with an :class:`Outcome`.

    ``cache`` may hold maps computed before flight (by ``validate``); they are used
    as they are and logged at the first step.
    """
    models = _Models(world.mission.params)
    dt = world.mission.params.milp.step_s
    cache = CtgCache() if cache is None else cache
    seq = Sequencer(world, cache)
    wind = Wind(world.mission.params, seed)
    events = sorted(world.mission.events, key=lambda e: e.at_s)
    x, command, recent = initial_state(world), np.zeros(3), None
    last_good: tuple[int, NDArray] | None = None      # (step it was solved at, its inputs)
    failures, k = 0, 0
    bounded: int | None = None          # the leg whose lower bound was logged last
    while True:
        t = k * dt
        while events and events[0].at_s <= t + 1e-9:
            ev = events.pop(0)
            try:
                world, change = apply_event(world, ev)
            except CtgplanError as exc:
                yield Outcome("aborted", t, f"event at {ev.at_s:g} s: {exc}")
                return
            if flight is not None:
                flight.world = world
            dropped = cache.invalidate(change.footprints) if change.footprints else []
            if change.kind == "parameters":
                models = _Models(world.mission.params)
                wind.reconfigure(world.mission.params)
            seq.on_change(world, change, x)
            yield EventRecord(t, change.description, tuple(dropped))
        for tr in seq.advance(world, x, recent):
            yield TransitionRecord(t, tr)
        leg = seq.leg_index
        if leg is not None and leg != bounded and leg < len(world.mission.waypoints):
            bounded = leg
            try:
                yield LegRecord(t, world.mission.waypoints[leg].name, mission_leg_bound(world, leg))
            except CtgplanError:        # a point off the terrain: validate says so; no bound
                pass
        if seq.done:
            yield Outcome("completed", t)
            return
        if t >= world.mission.params.simulation.max_sim_s:
            yield Outcome("timed_out", t, f"simulated-time limit of "
                          f"{world.mission.params.simulation.max_sim_s:g} s reached "
                          f"{seq.describe(world, x)}")
            return
        veh = models.vehicle
        xp = veh.step(x, command, veh.is_hover(x))
        try:
            step, task = _plan_step(world, seq, models, xp, t, last_good, k, command)
        except CtgplanError as exc:
            for note in cache.take_notes():
                yield MapRecord(t, note)
            yield Outcome("aborted", t, str(exc))
            return
        for note in cache.take_notes():
            yield MapRecord(t, note)
        waypoint = seq.current(world)
        if step.ok and step.inputs is not None:
            failures, last_good, new_command, fallback = 0, (k, step.inputs), step.inputs[0], None
        else:
            failures += 1
            new_command, fallback = _fallback(last_good, k, xp, models)
        yield _step_record(t, seq.phase, waypoint.name if waypoint else None, task, xp, step,
                           new_command, fallback)
        if failures >= world.mission.params.guidance.max_consecutive_failures:
            yield Outcome("aborted", t, f"{failures} planning failures in a row "
                          f"(last: {step.message})")
            return
        x, samples = _integrate(models.truth, wind, x, command, t, dt, seq.phase)
        seq.observe_prediction(xp, x)
        recent = samples.states
        c = clearances(world.env, samples.states)
        samples = replace(samples, building_ft=c.building_ft, zone_ft=c.zone_ft,
                          terrain_ft=c.terrain_ft)
        yield samples
        for inc in incursions(c, samples.t_s, samples.states, GROUND_CONTACT_FT):
            yield IncursionRecord(inc)
        command, k = new_command, k + 1


def _plan_step(world: World, seq: Sequencer, models: _Models, xp: NDArray, t: float,
               last_good, k: int, command: NDArray) -> tuple[StepPlan, Task | NoTask]:
    """One step's task and plan from the predicted state ``xp``; ``command`` is the
    one flown until then (the move-suppression term of hover arrivals starts from it)."""
    task = seq.task(world, xp, models.vehicle)
    sim = world.mission.params.simulation
    if isinstance(task, NoTask):
        return StepPlan((), None, None, task.reason), task
    if any(abs(t - f) < 1e-9 for f in sim.fail_solves_at_s):
        return StepPlan((), None, None, "injected solver failure"), task
    hint = None
    if world.mission.params.milp.warm_start and last_good is not None and isinstance(task, GoTask):
        j, inputs = last_good
        shift = k - j + 1
        if shift < len(inputs):
            hint = np.vstack([inputs[shift:], np.repeat(inputs[-1:], shift, axis=0)])
    try:
        return solve_task(task, models.vehicle, models.vehicle2, xp, models.settings,
                          models.options, hint,
                          models.params.guidance.hover_input_rate_weight, command), task
    except Exception as exc:  # noqa: BLE001 - a failed step falls back; it never ends the run
        return StepPlan((), None, None, f"planning error: {type(exc).__name__}: {exc}"), task


def _fallback(last_good, k: int, xp: NDArray, models: _Models) -> tuple[NDArray, str]:
    """The rest of the last good plan, else brake to hover (commands -v / BRAKE_TIME_S)."""
    if last_good is not None:
        j, inputs = last_good
        if k - j < len(inputs):
            return inputs[k - j].copy(), "plan"
    veh = models.vehicle
    u = -xp[3:6] / BRAKE_TIME_S
    lim = np.array([veh.hover.max_accel_h_fps2, veh.hover.max_accel_h_fps2, veh.max_accel_z_fps2])
    return np.clip(u, -lim, lim), "hover"


def _integrate(truth: TruthModel, wind: Wind, x: NDArray, command: NDArray, t: float,
               dt: float, phase: str) -> tuple[NDArray, Samples]:
    n = max(int(round(dt / truth.substep_s)), 1)
    states, winds, times, flags = [], [], [], []
    for i in range(n):
        winds.append(wind.velocity_fps())
        x, held = truth.step(x, command, wind.advance())
        states.append(x)
        flags.append(held)
        times.append(t + (i + 1) * dt / n)
    empty = np.zeros(0)
    return x, Samples(np.array(times), np.array(states), command.copy(), np.array(winds), phase,
                      empty, empty, empty, np.array(flags, dtype=int))


def _task_kind(task) -> str:
    return {GoTask: "go", ThroughTask: "through", ContourTask: "contour"}.get(type(task), "none")


def _task_goal(task) -> NDArray | None:
    if isinstance(task, GoTask):
        return np.asarray(task.goal_ft, float)
    if isinstance(task, ThroughTask):
        return np.asarray(task.goals_ft[0], float)
    if isinstance(task, ContourTask):
        return task.goal_ft
    return None


def _solve_record(p: Plan) -> SolveRecord:
    return SolveRecord(p.formulation, str(p.status), p.solver, float(p.objective),
                       p.arrival_step, p.n_vars, p.n_binaries, p.n_rows, p.iterations, p.hinted,
                       p.message, p.build_time_s, p.solve_time_s)


def _step_record(t, phase, waypoint, task, xp, step: StepPlan, command, fallback) -> StepRecord:
    bound = getattr(task, "max_speed_fps", None)
    return StepRecord(t, phase, waypoint, _task_kind(task), xp, _task_goal(task),
                      None if bound is None else float(bound), step.states,
                      tuple(_solve_record(p) for p in step.plans), np.asarray(command, float),
                      fallback, step.message)
