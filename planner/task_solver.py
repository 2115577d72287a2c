"""Solve one step's task: build, solve and read back its MILPs, in that order.

:func:`solve_task` never raises for a solver outcome: a :class:`StepPlan`
carries every plan (for the log) and, when one succeeded, the 3-D states and
commands over the horizon. A contour task is solved in the vertical plane
through the predicted position toward the local goal (:func:`to_plane`,
:func:`from_plane`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from .milp.baseline import build_baseline
from .milp.contour import Contour, build_contour, complete_contour
from .milp.formulation import Settings
from .milp.multi_waypoint import MultiWaypoint, build_multi_waypoint
from .milp.plan import Plan, extract
from .milp.single_goal import SingleGoal, solve_single_goal
from .milp.solve import SolverOptions, solve_model
from .milp.terrain_fit import TerrainFit, build_terrain_fit, fitted_profile
from .tasks import ContourTask, GoTask, StepPlan, Task, ThroughTask
from .vehicle import ANE, AU, NE, VNE, VU, U, VehicleModel


def solve_task(task: Task, vehicle: VehicleModel, vehicle2: VehicleModel, state0: NDArray,
               settings: Settings, options: SolverOptions, hint: NDArray | None = None,
               hover_input_rate_weight: float = 0.0, command: NDArray | None = None
               ) -> StepPlan:
    """Solve ``task`` from ``state0``; ``vehicle2`` is the two-axis model for contour flight.

    A hover arrival (``stay``) within twice its margins also prices the changes of
    its commands, from ``command`` (the one flown now) on, at
    ``hover_input_rate_weight`` per ft/s^2.
    """
    if isinstance(task, GoTask):
        veh = vehicle if task.vz_range_fps is None else replace(
            vehicle, min_speed_z_fps=task.vz_range_fps[0], max_speed_z_fps=task.vz_range_fps[1])
        c = task.corridor
        p = SingleGoal(veh, state0, np.asarray(task.goal_ft, float), task.max_speed_fps,
                       task.margin_h_ft, task.margin_z_ft, task.stay,
                       hover_input_rate_weight if _settling(task, state0) else 0.0, command,
                       None if c is None else c.rows(),
                       tuple(r.rows() for r in task.corridor_after) or None)
        if task.obstacles:          # guidance.planner: obstacle-milp (eqs. 1.41-1.47)
            f = build_baseline(p, [list(o) for o in task.obstacles], settings)
            return _as_step((extract(f, solve_model(f.model, options)),))
        return _as_step((solve_single_goal(p, settings, options, hint),))
    if isinstance(task, ThroughTask):
        mw = MultiWaypoint(vehicle, state0, task.goals_ft, task.max_speed_fps,
                           task.margin_h_ft, task.margin_z_ft)
        f = build_multi_waypoint(mw, settings)
        # not warm-started: the last plan as a hint (complete_multi_waypoint) measured
        # 0.91x and 1.09x on two sets of three routes (tests/bench/planner.py): no gain
        return _as_step((extract(f, solve_model(f.model, options)),))
    return _solve_contour(task, vehicle2, state0, settings, options, hint, vehicle.push_h_fps2)


def _settling(task: GoTask, state0: NDArray) -> bool:
    """A hover arrival already within twice its margins: where the dead-beat re-centring
    meets a model mismatch (the move-suppression term is needed there, and only there)."""
    goal = np.asarray(task.goal_ft, float)
    return task.stay and bool(np.linalg.norm(state0[NE] - goal[NE]) <= 2 * task.margin_h_ft
                              and abs(state0[U] - goal[U]) <= 2 * task.margin_z_ft)


def _as_step(plans: tuple[Plan, ...]) -> StepPlan:
    last = plans[-1]
    if not last.ok:
        return StepPlan(plans, None, None, f"{last.formulation}: {last.status} {last.message}".strip())
    return StepPlan(plans, last.states, last.inputs)


def _solve_contour(task: ContourTask, vehicle2: VehicleModel, state0: NDArray,
                   settings: Settings, options: SolverOptions, hint: NDArray | None = None,
                   push_ne_fps2: NDArray | None = None) -> StepPlan:
    """The terrain fit, then the contour MILP; ``hint`` (H, 3) commands (the last plan's,
    shifted) are taken into the plane and completed into a warm start. An estimated
    push (north, east) enters the plane's model along it and the damping across it."""
    push = np.zeros(2) if push_ne_fps2 is None else np.asarray(push_ne_fps2, float)
    fit_f = build_terrain_fit(TerrainFit(task.w_ft, task.ground_ft, task.max_segments), settings)
    fit = extract(fit_f, solve_model(fit_f.model, options))
    if not fit.ok or fit.x is None:
        return StepPlan((fit,), None, None, f"terrain fit failed: {fit.status} {fit.message}".strip())
    z_fit, slopes = fitted_profile(fit_f, fit.x)
    w_model, z_model = breakpoints(task.w_ft, z_fit, slopes)
    d = task.direction_ne
    c = np.array([-d[1], d[0]])
    x2 = _to_plane(state0, task.origin_ne_ft, d)
    goal_z = float(z_model[-1]) + task.height_ft
    need = abs(float(push @ c)) + \
        (task.cross_gain_per_s * abs(float(state0[VNE] @ c)) if task.damp_first else 0.0)
    plane = _plane_share(vehicle2.with_disturbance(np.array([push @ d])), need,
                         task.plane_keep_fps2)
    p = Contour(plane, x2, np.array([task.goal_w_ft, goal_z]), w_model, z_model,
                task.height_ft, task.margin_plus_ft, task.margin_minus_ft,
                max_speed_h_fps=task.max_speed_fps, margin_w_ft=task.margin_w_ft,
                margin_z_ft=task.margin_z_ft, stay=task.stay, center_weight=task.center_weight)
    f = build_contour(p, settings)
    start = None
    if hint is not None and len(hint) == settings.horizon:
        start = complete_contour(p, settings, f, np.column_stack([hint[:, NE] @ d, hint[:, U]]))
    plan = extract(f, solve_model(f.model, options, start))
    if not plan.ok or plan.states is None or plan.inputs is None:
        return StepPlan((fit, plan), None, None,
                        f"contour: {plan.status} {plan.message}".strip())
    states, inputs = _from_plane(plan.states, plan.inputs, state0, task,
                                 vehicle2.with_disturbance(np.array([push @ c])))
    return StepPlan((fit, plan), states, inputs)


CROSS_RESERVE_MIN = 0.1     # of the acceleration limit: a smaller push leaves the plane alone


def _plane_share(plane: VehicleModel, need_fps2: float, keep_fps2: float = 0.0
                 ) -> VehicleModel:
    """The plane's model with the acceleration the damping across the plane needs kept back.

    The damping across the plane (``-gain * v_cross - push``) needs ``need_fps2``; it gets
    that share of the limit's circle first and the plane's plan the rest, never under
    ``keep_fps2`` (the braking the contour speed bound counts on) nor a tenth of the
    limit. Without it a plan that accelerates along the plane at the limit left the
    damping nothing: a crosswind carried the vehicle off the plane's terrain profile
    (15 ft/s on Jacksboro's contour legs: 130 ft/s across the plane, into the ground),
    and so did a turn at a transition passed at speed (calm Jacksboro: 86 ft/s across
    W3's plane, still 37 ft/s 20 s later; in wind, 115 ft into the ground at W4). A
    need under a tenth of the limit leaves the plane as it is.
    """
    modes = []
    for m in (plane.hover, plane.cruise):
        a = m.max_accel_h_fps2
        floor = min(a, max(keep_fps2, CROSS_RESERVE_MIN * a))
        keep = a if need_fps2 < CROSS_RESERVE_MIN * a else \
            float(np.sqrt(max(a * a - need_fps2 * need_fps2, floor * floor)))
        modes.append(replace(m, max_accel_h_fps2=keep))
    return replace(plane, hover=modes[0], cruise=modes[1])


def breakpoints(w: NDArray, z: NDArray, slopes: NDArray, tol: float = 1e-6
                ) -> tuple[NDArray, NDArray]:
    """The fitted profile's ends and slope changes only (thesis: "selects 6 points").

    The contour MILP needs one location binary per segment and step, so it is
    given the at most alpha_nbrlim + 1 points that define the fitted model.
    """
    change = np.abs(np.diff(slopes)) > tol * np.maximum(1.0, np.abs(slopes[1:]))
    keep = np.concatenate([[True], change, [True]])
    return np.asarray(w)[keep], np.asarray(z)[keep]


def _to_plane(x: NDArray, origin: NDArray, d: NDArray) -> NDArray:
    """(w, z, vw, vz, aw, az) of a 9-state in the plane through ``origin`` along ``d``."""
    w = (x[NE] - origin) @ d
    return np.array([w, x[U], x[VNE] @ d, x[VU], x[ANE] @ d, x[AU]])


def _from_plane(states2: NDArray, inputs2: NDArray, state0: NDArray, task: ContourTask,
                vehicle2: VehicleModel) -> tuple[NDArray, NDArray]:
    """3-D states and commands: the plane's plan plus a damped motion across the plane.

    The contour MILP cannot see the velocity across its plane; a command of
    ``-gain * v_cross`` (held per step) brings it to rest while the plane is
    re-aimed at every step, cut so that the acceleration across the plane and the
    plan's along it stay inside the horizontal limit's circle. The across-plane
    motion is predicted with the plane model's own horizontal axis (exact, hover
    mode), ``vehicle2`` carrying the estimated push across the plane, which the
    command also cancels (``-gain * v_cross - push``: offset-free damping).
    """
    d = task.direction_ne
    c = np.array([-d[1], d[0]])
    h = len(inputs2)
    x = np.array([(state0[NE] - task.origin_ne_ft) @ c, 0.0, state0[VNE] @ c, 0.0,
                  state0[ANE] @ c, 0.0])
    cross = [x]
    u_cross = np.zeros(h)
    alpha, beta = vehicle2.hover.a[4, 4], vehicle2.hover.b[4, 0]
    a_max = vehicle2.hover.max_accel_h_fps2
    for t in range(h):
        # what the plane's plan leaves of the horizontal acceleration limit (a circle)
        room = float(np.sqrt(max(a_max ** 2 - states2[t + 1, 4] ** 2, 0.0)))
        push = vehicle2.push_h_fps2[0]
        a_next = np.clip(alpha * cross[-1][4] - beta * (task.cross_gain_per_s * cross[-1][2] + push),
                         -room, room)
        u_cross[t] = (a_next - alpha * cross[-1][4]) / beta
        cross.append(vehicle2.step(cross[-1], np.array([u_cross[t], 0.0]), True))
    across = np.array(cross)
    states = np.zeros((h + 1, 9))
    for k in range(3):          # position, velocity, acceleration
        states[:, 3 * k:3 * k + 2] = np.outer(states2[:, 2 * k], d) + np.outer(across[:, 2 * k], c)
        states[:, 3 * k + 2] = states2[:, 2 * k + 1]
    states[:, NE] += task.origin_ne_ft
    inputs = np.zeros((h, 3))
    inputs[:, NE] = np.outer(inputs2[:, 0], d) + np.outer(u_cross, c)
    inputs[:, U] = inputs2[:, 1]
    return states, inputs
