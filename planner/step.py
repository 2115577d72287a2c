"""One planning step (thesis §4.3.2), in order: predict -> task -> hint -> solve -> fallback.

At time t, on the measured state x(t) and the command being flown:

1. **predict** the state at t + dt, because the new commands can only apply
   once the solve is done (:func:`predict`);
2. **task**: compute the CTG maps the step needs (ahead, and the current
   leg's), then build the task (:func:`.task_builder.build_task`); off the
   map's window, map again from the predicted position;
3. **hint**: the last good plan's commands, shifted to this step (warm start);
4. **solve** the task's MILPs (:func:`.task_solver.solve_task`);
5. **fallback** when it failed (a solver status, no route, an injected fault):
   the rest of the last good plan, else braking to hover.

:class:`PlanningStep` keeps what carries from one step to the next: the last
good plan, the count of failures in a row and the prediction error (which the
``auto`` local-goal rule reads). A map that cannot be computed raises its
:class:`~ctgplan.missions.errors.CtgplanError` (the mission cannot go on); a
model that cannot be built is a failed step (:class:`ModelError`); anything
else is a bug and is not hidden.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..missions.errors import ModelError
from ..missions.names import LocalGoalRule, Planner
from ..missions.params import Params
from ..terrain.world import World
from .ctg_cache import CtgCache, MapComputed
from .knowledge import ground_of, world_bodies
from .local_goal import Route
from .milp.formulation import Settings
from .milp.plan import Plan
from .milp.solve import SolverOptions
from .phases import Phases
from .records import SolveRecord, StepRecord
from .sensor import HEADING_MIN_SPEED_FPS, Occluders, seen_way_ft, sensed_speed_fps
from .task_builder import OffWindow, build_task, leg_map, map_requests, no_route
from .task_solver import solve_task
from .tasks import ContourTask, GoTask, NoTask, StepPlan, Task, task_goal, task_kind
from .truth import TruthModel
from .vehicle import POS, VEL, VehicleModel, effective_disturbance, vehicle_lag_s
from .visibility import VisibilityRoute, build_route

BRAKE_TIME_S = 2.0           # the hover fallback commands -v / BRAKE_TIME_S


class Models:
    """Vehicle models, truth model, solver settings and options of one parameter set."""

    def __init__(self, p: Params) -> None:
        self.params = p
        self.vehicle = VehicleModel.from_params(p.vehicle, p.milp)
        self.vehicle2 = VehicleModel.from_params(p.vehicle, p.milp, axes=2)
        self.truth = TruthModel.from_params(p)
        m = p.milp
        self.settings = Settings.from_params(m)
        self.options = SolverOptions.from_params(m)


@dataclass(frozen=True)
class StepWall:
    """Wall-clock seconds of one step: the CTG maps it waited for, the rest outside the
    model builds and solves (local goal, free region, hint, fallback), the whole step (its
    latency) and the maps computed ahead in it (off its critical path: not in the total)."""

    task_s: float
    maps_s: float
    total_s: float
    ahead_s: float = 0.0


@dataclass(frozen=True)
class StepResult:
    """What one step decided: the command flown from t + dt, and why."""

    t_s: float
    predicted: NDArray            # (9,) the state at t + dt the task was built from
    task: Task | NoTask
    plan: StepPlan
    command: NDArray              # (3,) flown from t + dt
    fallback: str | None          # None, or: plan | hover
    push_fps2: NDArray | None = None   # (2,) the disturbance the plan's model carried
    wind_error_fps: float | None = None  # the wind margin kept off the airspeed (with a push)
    wall: StepWall | None = None  # the step's wall-clock time, by part

    def record(self, phase: str, waypoint: str | None) -> StepRecord:
        bound = getattr(self.task, "max_speed_fps", None)
        w = self.wall or StepWall(task_s=0.0, maps_s=0.0, total_s=0.0)
        return StepRecord(t_s=self.t_s, phase=phase, waypoint=waypoint, task=task_kind(self.task),
                          predicted=self.predicted, goal_ft=task_goal(self.task),
                          speed_bound_fps=None if bound is None else float(bound),
                          plan_states=self.plan.states,
                          solves=tuple(_solve_record(p) for p in self.plan.plans),
                          command=np.asarray(self.command, float), fallback=self.fallback,
                          message=self.plan.message, disturbance_fps2=self.push_fps2,
                          damp_first=getattr(self.task, "damp_first", None),
                          wind_error_fps=self.wind_error_fps, wall_task_s=w.task_s,
                          wall_maps_s=w.maps_s, wall_total_s=w.total_s, wall_ahead_s=w.ahead_s)


def sensed_task(world: World, task: Task | NoTask, xp: NDArray, vehicle: VehicleModel,
                seen_ft: float | None = None) -> Task | NoTask:
    """With a sensor, the task's speed bound held to stopping inside what the vehicle has
    seen (the clearance kept, after the command lag, the look period and the delay):
    ``seen_ft`` of its way ahead (:func:`.sensor.seen_way_ft`; default the range). The plan
    never counts on space the vehicle has not seen."""
    s = world.mission.sensor
    bound = getattr(task, "max_speed_fps", None)
    if s is None or not s.braking or bound is None:
        return task
    speed = float(np.linalg.norm(xp[VEL][:2]))
    heading = xp[VEL][:2] / speed if speed > 1e-6 else None
    brake = vehicle.braking_fps2(world.mission.params.local_goal.brake_accel_fps2, heading)
    cap = sensed_speed_fps(s, brake, vehicle_lag_s(vehicle, vertical=False),
                           world.mission.params.ctg.clearance_ft, seen_ft, vehicle.dt_s)
    return task if cap >= bound else replace(task, max_speed_fps=cap)   # type: ignore[arg-type]


def turn_radius_ft(x: NDArray, vehicle: VehicleModel) -> float:
    """The radius of a turn at the horizontal speed of ``x`` and the vehicle's least
    horizontal acceleration limit, ft."""
    a = min(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)
    return float(np.linalg.norm(x[VEL][:2]) ** 2 / a)


def predict(vehicle: VehicleModel, x: NDArray, command: NDArray) -> NDArray:
    """The state one step on under ``command`` (the planner's own model, with its drift)."""
    return vehicle.step(x, command, vehicle.is_hover(x))


def push_error_fps2(predicted: NDArray, measured: NDArray, dt_s: float) -> NDArray:
    """The push the last step's prediction missed (north, east), ft/s^2: its horizontal
    velocity error over the step."""
    return (measured[VEL][:2] - predicted[VEL][:2]) / dt_s


def update_disturbance(estimate_fps2: NDArray, predicted: NDArray, measured: NDArray,
                       dt_s: float, gain: float, max_fps2: float) -> NDArray:
    """The horizontal acceleration disturbance estimate after one step (offset-free tracking).

    A constant push d on v' = a + d moves the velocity by d dt over a step and
    leaves the acceleration's lag alone, so the velocity's one-step prediction
    error (the prediction holding the estimate as the model carried it) is the
    estimate's error times dt; the estimate moves by ``gain`` of it, its norm held
    at ``max_fps2``.
    """
    d = effective_disturbance(estimate_fps2) + gain * push_error_fps2(predicted, measured, dt_s)
    norm = float(np.linalg.norm(d))
    return d * (max_fps2 / norm) if norm > max_fps2 else d


def wind_miss_fps(predicted: NDArray, measured: NDArray, dt_s: float, drag_per_s: float
                  ) -> float:
    """The wind the last step's prediction missed, ft/s: its horizontal velocity error
    over the step, as a push (ft/s^2), over the drag that makes a wind a push (0: no
    drag). It is what the estimate was off by, before its update takes part of it up."""
    if drag_per_s <= 0:
        return 0.0
    return float(np.linalg.norm(push_error_fps2(predicted, measured, dt_s))) / drag_per_s


class PlanningStep:
    """The planner of a flight, one step at a time (:meth:`plan`)."""

    def __init__(self, params: Params, cache: CtgCache) -> None:
        self.models, self.cache = Models(params), cache
        self.last_good: tuple[int, NDArray] | None = None   # (step it was solved at, its inputs)
        self.failures = 0             # failed steps in a row
        self.disturbance = 0.0        # decaying peak of the one-step prediction error
        self.push_fps2 = np.zeros(2)  # estimated horizontal acceleration disturbance (wind)
        self.wind_error_fps = 0.0     # decaying peak of the wind the estimate missed, ft/s
        self._routes: dict[str, VisibilityRoute] = {}     # guidance.planner: visibility
        self._routes_env: object = None                    # the environment they were built in
        self._occluders: tuple[object, Occluders] | None = None   # (environment, its buildings)

    def reconfigure(self, params: Params) -> None:
        """New parameters (a set_parameters event) from the next step on."""
        self.models = Models(params)

    def plan(self, world: World, phases: Phases, x: NDArray, command: NDArray,
             t: float, k: int) -> StepResult:
        """Step ``k`` at time ``t`` from the measured state ``x``, flying ``command``."""
        t0, maps0 = time.perf_counter(), len(self.cache.notes)
        result = self._plan(world, phases, x, command, t, k)
        notes = self.cache.notes[maps0:]
        ahead_s = sum(n.wall_time_s for n in notes if n.background)
        maps_s = sum(n.wall_time_s for n in notes if not n.background)
        total_s = time.perf_counter() - t0 - ahead_s
        solved_s = sum(p.build_time_s + p.solve_time_s for p in result.plan.plans)
        return replace(result, wall=StepWall(max(total_s - maps_s - solved_s, 0.0), maps_s,
                                             total_s, ahead_s))

    def _plan(self, world: World, phases: Phases, x: NDArray, command: NDArray,
              t: float, k: int) -> StepResult:
        vehicle = self._vehicle()
        push = None if vehicle.drift is None else vehicle.push_h_fps2
        margin = None if vehicle.drift is None else vehicle.wind_error_fps
        xp = predict(vehicle, x, command)                                 # 1. predict
        task, way = self._task(world, phases, xp, vehicle, k)             # 2. task
        task = sensed_task(world, task, xp, vehicle, self._seen_ft(world, task, xp, way))
        hint = self._hint(world, task, k)                                 # 3. hint
        plan = self._solve(world, task, xp, t, hint, command, vehicle)    # 4. solve
        self._map_ahead(world, phases, xp, plan, k)
        if plan.ok and plan.inputs is not None:
            self.failures, self.last_good = 0, (k, plan.inputs)
            return StepResult(t, xp, task, plan, plan.inputs[0], None, push, margin)
        self.failures += 1                                                # 5. fallback
        fallback_command, kind = self._fallback(k, xp)
        return StepResult(t, xp, task, plan, fallback_command, kind, push, margin)

    def forget_plan(self) -> None:
        """A sighting: the last plan was made without what was seen, so a step that fails
        falls back on braking to hover, not on the rest of that plan."""
        self.last_good = None

    def observe(self, predicted: NDArray, measured: NDArray) -> None:
        """The one-step prediction error, ft and ft/s (max of both): what the model misses.

        Kept as a peak decaying by a fifth per step, so one gust keeps ``auto``
        on the free disc for a few seconds.
        """
        err = max(float(np.linalg.norm(measured[POS] - predicted[POS])),
                  float(np.linalg.norm(measured[VEL] - predicted[VEL])))
        self.disturbance = max(err, 0.8 * self.disturbance)
        m = self.models
        gain = m.params.milp.disturbance_gain
        if gain > 0:
            lim = min(m.vehicle.hover.max_accel_h_fps2, m.vehicle.cruise.max_accel_h_fps2)
            self.push_fps2 = update_disturbance(self.push_fps2, predicted, measured,
                                                m.vehicle.dt_s, gain, lim)
            self.wind_error_fps = max(wind_miss_fps(predicted, measured, m.vehicle.dt_s,
                                                    m.params.simulation.drag_per_s),
                                      0.8 * self.wind_error_fps)

    def _vehicle(self) -> VehicleModel:
        """The plan's model: the vehicle's, with the estimated disturbance's drift (none with
        ``disturbance_gain`` 0, also after a set_parameters event turned it off)."""
        m = self.models
        if m.params.milp.disturbance_gain <= 0:
            return m.vehicle
        return m.vehicle.with_disturbance(
            self.push_fps2, m.params.guidance.airspeed_gust_margin * self.wind_error_fps)

    def take_notes(self) -> list[MapComputed]:
        """The CTG maps computed since the last call, for the log."""
        return self.cache.take_notes()

    # -- 2. task -------------------------------------------------------------------------------
    def _sight(self, world: World) -> bool:
        """``local_goal.rule``: the farthest point in sight, or the thesis's free disc
        (``auto``: in sight while the prediction error stays small)."""
        lg = world.mission.params.local_goal
        return lg.rule == LocalGoalRule.SIGHT or (
            lg.rule == LocalGoalRule.AUTO and self.disturbance <= lg.max_error)

    def _mapless(self, world: World, name: str | None) -> bool:
        """An urban leg flown by one of the thesis's alternatives (no CTG map)."""
        if name is None or world.mission.params.guidance.planner == Planner.CTG:
            return False
        wp = next((w for w in world.mission.waypoints if w.name == name), None)
        return wp is not None and wp.type.environment == "urban"

    def _route(self, world: World, name: str, xp: NDArray) -> VisibilityRoute:
        """The visibility route toward ``name``, built once per leg and environment."""
        if self._routes_env is not world.env:
            self._routes, self._routes_env = {}, world.env
        if name not in self._routes:
            wp = next(w for w in world.mission.waypoints if w.name == name)
            self._routes[name] = build_route(world.env, xp[POS], world.position_ft(wp),
                                             world.mission.params.ctg.clearance_ft)
        return self._routes[name]

    def _task(self, world: World, phases: Phases, xp: NDArray, vehicle: VehicleModel, k: int
              ) -> tuple[Task | NoTask, Route | None]:
        """The step's task, and the route it follows (a CTG map, a visibility route; None)."""
        phases.hold_point(xp, world.mission.params.guidance.rest_speed_fps)
        self.cache.retire(phases.behind(world))          # finished legs' maps: memory back
        for req in map_requests(world, phases, xp):      # needed later: off the critical path
            if not self.cache.has(world, req.waypoint) and not self._mapless(world, req.waypoint):
                self.cache.get(world, req.waypoint, req.from_ft, req.reason, background=True)
        name = leg_map(world, phases)
        sight = self._sight(world)
        if self._mapless(world, name):
            assert name is not None
            route = self._route(world, name, xp) \
                if world.mission.params.guidance.planner == Planner.VISIBILITY else None
            task = build_task(world, phases, xp, vehicle, route, sight)
            return (no_route(name, xp) if isinstance(task, OffWindow) else task), route
        ctg = None if name is None else self.cache.current(world, name, xp[POS], k)
        task = build_task(world, phases, xp, vehicle, ctg, sight)
        if isinstance(task, OffWindow) and name is not None:
            # off the map's window (after a detour or an event): map again from here
            ctg = self.cache.remap(world, name, xp[POS], turn_radius_ft(xp, vehicle))
            task = build_task(world, phases, xp, vehicle, ctg, sight)
        if isinstance(task, OffWindow):
            return no_route(name or "?", xp), None
        return task, ctg

    def _seen_ft(self, world: World, task: Task | NoTask, xp: NDArray, route: Route | None
                 ) -> float | None:
        """With a sensor: how far the vehicle sees along its way (the route from the
        predicted position; straight to the goal without one), for the braking rule."""
        s = world.mission.sensor
        goal = task_goal(task)
        if s is None or not s.braking or goal is None:
            return None
        way = route.path_to_goal(xp[POS]) if route is not None else np.vstack([xp[POS], goal])
        if self._occluders is None or self._occluders[0] is not world.env:
            self._occluders = (world.env, Occluders.of(world_bodies(world)))
        speed = float(np.linalg.norm(xp[VEL][:2]))
        heading = xp[VEL][:2] / speed if speed >= HEADING_MIN_SPEED_FPS else None
        return seen_way_ft(s, xp[POS], heading, way, self._occluders[1], ground_of(world))

    def _map_ahead(self, world: World, phases: Phases, xp: NDArray, plan: StepPlan, k: int) -> None:
        """The window's edge ahead (on the plan's way over ``guidance.map_lead_s``, or flying
        straight on without a plan): a larger map, used once the lead time has passed."""
        name, lead_s = leg_map(world, phases), world.mission.params.guidance.map_lead_s
        if name is None or self._mapless(world, name) or lead_s <= 0:
            return
        steps = max(int(np.ceil(lead_s / self.models.vehicle.dt_s - 1e-9)), 1)
        path = plan.states[1:steps + 1, :2] if plan.ok and plan.states is not None else None
        if self.cache.nearing_edge(world, name, xp[POS], xp[VEL], lead_s, path):
            self.cache.ahead(world, name, xp[POS], turn_radius_ft(xp, self._vehicle()), k + steps)

    # -- 3. hint, 4. solve ---------------------------------------------------------------------
    def _hint(self, world: World, task: Task | NoTask, k: int) -> NDArray | None:
        """The last good plan's commands from this step on, the last one repeated."""
        if not (world.mission.params.milp.warm_start and self.last_good is not None
                and isinstance(task, GoTask | ContourTask)):
            return None
        j, inputs = self.last_good
        shift = k - j + 1
        if shift >= len(inputs):
            return None
        return np.vstack([inputs[shift:], np.repeat(inputs[-1:], shift, axis=0)])

    def _solve(self, world: World, task: Task | NoTask, xp: NDArray, t: float,
               hint: NDArray | None, command: NDArray, vehicle: VehicleModel) -> StepPlan:
        if isinstance(task, NoTask):
            return StepPlan((), None, None, task.reason)
        if any(abs(t - f) < 1e-9 for f in world.mission.params.simulation.fail_solves_at_s):
            return StepPlan((), None, None, "injected solver failure")
        m = self.models
        try:
            return solve_task(task, vehicle, m.vehicle2, xp, m.settings, m.options, hint,
                              m.params.guidance.hover_input_rate_weight, command)
        except ModelError as exc:     # a model that cannot be built: this step falls back
            return StepPlan((), None, None, f"planning error: {exc}")

    # -- 5. fallback ---------------------------------------------------------------------------
    def _fallback(self, k: int, xp: NDArray) -> tuple[NDArray, str]:
        """The rest of the last good plan, else brake to hover (commands -v / BRAKE_TIME_S)."""
        if self.last_good is not None:
            j, inputs = self.last_good
            if k - j < len(inputs):
                return inputs[k - j].copy(), "plan"
        veh = self.models.vehicle
        u = -xp[VEL] / BRAKE_TIME_S
        lim = np.array([veh.hover.max_accel_h_fps2, veh.hover.max_accel_h_fps2, veh.max_accel_z_fps2])
        return np.clip(u, -lim, lim), "hover"


def _solve_record(p: Plan) -> SolveRecord:
    return SolveRecord(p.formulation, str(p.status), p.solver, float(p.objective),
                       p.arrival_step, p.n_vars, p.n_binaries, p.n_rows, p.iterations, p.hinted,
                       p.message, p.build_time_s, p.solve_time_s)
