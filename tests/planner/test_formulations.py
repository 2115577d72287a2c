"""The thesis's formulations: its examples, a hand-derived optimum, and properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ctgplan.missions.model import Building
from ctgplan.missions.params import MilpParams, VehicleParams
from ctgplan.planner.milp.baseline import build_baseline, building_faces
from ctgplan.planner.milp.blocks import polygon_norm
from ctgplan.planner.milp.contour import Contour, build_contour
from ctgplan.planner.milp.formulation import Settings
from ctgplan.planner.milp.multi_waypoint import MultiWaypoint, build_multi_waypoint
from ctgplan.planner.milp.plan import extract
from ctgplan.planner.milp.single_goal import (
    SingleGoal,
    build_single_goal,
    complete_single_goal,
    solve_single_goal,
)
from ctgplan.planner.milp.solve import SolverOptions, SolveStatus, solve_model
from ctgplan.planner.milp.terrain_fit import TerrainFit, build_terrain_fit, fitted_profile
from ctgplan.planner.vehicle import VehicleModel

# thesis §3.1.2 / §2.5 values, in the thesis's own units (the MILP is unit-free)
THESIS = VehicleParams(vlim_fps=5, max_speed_h_fps=40, min_speed_z_fps=-3, max_speed_z_fps=3,
                       max_accel_h_hover_fps2=2, max_accel_h_cruise_fps2=2,
                       min_accel_z_fps2=-2, max_accel_z_fps2=2)
VEH = VehicleModel.from_params(THESIS, MilpParams())
DISTINCT = VehicleModel.from_params(
    VehicleParams(max_accel_h_hover_fps2=3.0, max_accel_h_cruise_fps2=6.5), MilpParams())
RENEGADE = VehicleModel.from_params(VehicleParams(), MilpParams())


def solve(f, **kw):
    return extract(f, solve_model(f.model, SolverOptions(**kw)),
                   tuple(n for n in f.model.var_blocks if n.startswith("TimeBin")))


def start(z=10.0, v=(0.0, 0.0)):
    x = np.zeros(9)
    x[2], x[3], x[4] = z, *v
    return x


def assert_dynamics(vehicle, plan, tol=1e-5):
    for t in range(len(plan.inputs)):
        hov = plan.hover[t] if plan.hover is not None else True
        nxt = vehicle.step(plan.states[t], plan.inputs[t], bool(hov))
        np.testing.assert_allclose(plan.states[t + 1], nxt, atol=tol)


def test_hand_checkable_single_goal_minimum_arrival_step():
    # A vertical climb of 3 from rest, tau_z = dt = 1, |a_z| <= 2, |v_z| <= 3. Exact ZOH with
    # e = exp(-1): from rest, z1 = (1/2 - e) u0, v1 = e u0, a1 = (1 - e) u0, and
    # z2 = 0.7325 u0 + 0.1321 u1, v2 = 0.7675 u0 + 0.3679 u1, a2 = 0.2325 u0 + 0.6321 u1.
    # Keeping a1, a2 <= 2 and v2 <= 3: u0 <= 3.164, then u1 <= (3 - 2.428) / 0.368 = 1.554,
    # so z2 <= 2.318 + 0.205 = 2.52 < 3 (u0 is the better lever: 0.95 ft of z per unit of
    # v2 against 0.36 for u1). Two steps cannot do it; three can (v_z = 3 adds up to 3 more),
    # and since z3 is continuous in u2 the plan can end exactly at 3: the optimum is t = 3.
    x0 = start(0.0)
    f = build_single_goal(SingleGoal(VEH, x0, np.array([0.0, 0.0, 3.0])), Settings(horizon=6))
    plan = solve(f)
    assert plan.status == SolveStatus.OPTIMAL and plan.arrival_step == 3
    assert plan.states[2, 2] <= 2.53
    assert plan.terms["vzerr"] == pytest.approx(0, abs=1e-6)
    assert plan.terms["azerr"] == pytest.approx(0, abs=1e-6)
    assert plan.states[3, 2] == pytest.approx(3.0, abs=1e-5)
    assert_dynamics(VEH, plan)


@pytest.mark.parametrize("limits", ["thesis", "physical"])
def test_fig_3_1_passes_the_first_waypoint_then_reaches_the_second(limits):
    # the thesis's soft limits: exactly at the points (zero margins) the exact-ZOH model
    # needs 16 steps; a half-unit arrival margin (eqs. 1.20-1.25) brings the second waypoint
    # inside H = 15. Physical limits (hard accelerations, polygons inside the circles) need
    # one step more, and never exceed a limit on the way.
    p = MultiWaypoint(VEH, start(), np.array([[40, 35, 10], [80, 0, 10.0]]), margin_h_ft=0.5,
                      margin_z_ft=0.5)
    h = 15 if limits == "thesis" else 16
    plan = solve(build_multi_waypoint(p, Settings(horizon=h, limits=limits)))
    t1, t2 = plan.arrival_steps
    assert plan.status == SolveStatus.OPTIMAL and t1 is not None and t2 is not None
    assert t1 < t2 <= h
    assert polygon_norm(*(plan.states[t1, :2] - [40, 35]), 16) <= 0.5 + 1e-6
    assert polygon_norm(*(plan.states[t2, :2] - [80, 0]), 16) <= 0.5 + 1e-6
    assert_dynamics(VEH, plan)
    if limits == "physical":
        x = plan.states
        assert np.hypot(x[1:, 6], x[1:, 7]).max() <= VEH.hover.max_accel_h_fps2 + 1e-6
        assert np.abs(x[1:, 8]).max() <= VEH.max_accel_z_fps2 + 1e-6
        return
    exact = solve(build_multi_waypoint(MultiWaypoint(VEH, start(), p.goals_ft),
                                       Settings(horizon=16, limits=limits)))
    assert exact.arrival_steps[1] == 16


def test_fig_3_2_four_waypoints_by_repeated_two_waypoint_solves():
    goals = np.array([[30, -30, 10], [60, 0, 15], [90, 30, 20], [120, 0, 15.0]])
    x, k, reached, t = start(), 0, [], 0
    while k < len(goals) and t < 80:
        pair = goals[k:k + 2]
        plan = solve(build_multi_waypoint(MultiWaypoint(VEH, x, pair, margin_h_ft=1.0,
                                                        margin_z_ft=1.0), Settings(horizon=15)))
        assert plan.ok
        x = VEH.step(x, plan.inputs[0], True)
        t += 1
        if polygon_norm(*(x[:2] - goals[k, :2]), 16) <= 1.0 + 1e-6 and abs(x[2] - goals[k, 2]) <= 1.0 + 1e-6:
            reached.append(t)
            k += 1
    assert len(reached) == 4 and reached == sorted(reached)
    assert t < 60


def test_fig_3_3_terrain_fit_is_the_hand_derived_optimum():
    # 6 points, at most 4 segments: one interior point must lie on the line of its
    # neighbours. Making point j collinear costs (equal spacing, ends fixed):
    #   j = 20: z3 >= 2*15 - 10 = 20 (raise 15); j = 40: z3 = (15+10)/2 = 12.5 (raise 7.5);
    #   j = 60: z4 = (5+20)/2 = 12.5 (raise 2.5); j = 80: z4 >= 2*20 - 15 = 25 (raise 15).
    # The optimum raises point 4 (w = 60) by 2.5.
    w, z = np.arange(0, 101, 20.0), np.array([10, 15, 5, 10, 20, 15.0])
    for fast in (True, False):
        f = build_terrain_fit(TerrainFit(w, z, 4), Settings(fast=fast))
        r = solve_model(f.model)
        zf, alpha = fitted_profile(f, r.x)
        assert r.status == SolveStatus.OPTIMAL and r.objective == pytest.approx(2.5, abs=1e-6)
        np.testing.assert_allclose(zf, [10, 15, 5, 12.5, 20, 15], atol=1e-6)
        assert (zf >= z - 1e-9).all() and zf[0] == 10 and zf[-1] == 15
        assert np.count_nonzero(np.abs(np.diff(alpha)) > 1e-6) + 1 <= 4


def test_fig_3_4_contour_flight_stays_inside_the_band():
    w = np.arange(0, 101, 20.0)
    zf = np.array([10, 15, 5, 12.5, 20, 15.0])
    veh2 = VehicleModel.from_params(THESIS, MilpParams(), axes=2)
    x0 = np.array([0.0, 10 + 20, 5, 0, 0, 0])
    plan = solve(build_contour(Contour(veh2, x0, np.array([100, 35.0]), w, zf, 20, 2, 1),
                               Settings(horizon=12)))
    assert plan.ok
    ref = np.interp(plan.states[:, 0], w, zf) + 20
    dz = plan.states[:, 1] - ref
    assert (dz <= 2 + 1e-5).all() and (dz >= -1 - 1e-5).all()
    assert plan.states[-1, 0] > plan.states[0, 0] + 50       # it does head for the goal
    assert_dynamics(veh2, plan)


def test_contour_center_weight_pulls_the_plan_to_the_commanded_height():
    # flat reference at 20 ft above flat ground, band -1/+2; start at rest at the band's
    # lower edge, the goal far beyond the horizon. Eq. 3.47 alone has no reason to climb
    # (energy only); the centre term brings z to the reference within the horizon.
    veh2 = VehicleModel.from_params(THESIS, MilpParams(), axes=2)
    w, zf = np.array([0.0, 500.0]), np.zeros(2)
    x0 = np.array([0.0, 19.0, 5, 0, 0, 0])
    plans = {cw: solve(build_contour(Contour(veh2, x0, np.array([400, 20.0]), w, zf, 20, 2, 1,
                                             center_weight=cw), Settings(horizon=10)))
             for cw in (0.0, 1.0)}
    assert all(p.ok for p in plans.values())
    assert np.abs(plans[0.0].states[:, 1] - 19.0).max() < 0.05      # stays at the edge
    assert abs(plans[1.0].states[-1, 1] - 20.0) < 0.05                # reaches the middle
    assert (plans[1.0].states[:, 1] >= 19.0 - 1e-6).all()
    assert_dynamics(veh2, plans[1.0])


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vn=st.floats(-20, 20), ve=st.floats(-20, 20), dn=st.floats(-60, 60),
       de=st.floats(-60, 60), distinct=st.booleans())
def test_fast_and_as_written_agree(vn, ve, dn, de, distinct):
    vehicle = DISTINCT if distinct else VEH
    p = SingleGoal(vehicle, start(10, (vn, ve)), np.array([dn, de, 12.0]))
    s = Settings(horizon=5)
    fast = solve_single_goal(p, s, SolverOptions())
    slow = solve(build_single_goal(p, Settings(horizon=5, fast=False)), absolute_gap=1e-2,
                 time_limit_s=60)
    assert slow.status == SolveStatus.OPTIMAL and fast.status == SolveStatus.OPTIMAL
    assert fast.objective == pytest.approx(slow.objective, abs=2e-2)


def test_lazy_mode_binaries_reach_the_full_models_optimum():
    # from rest the plan starts in hover: the first relaxation accelerates too hard at
    # low speed, the second adds binaries there; both builds give the same optimum
    p = SingleGoal(DISTINCT, start(50), np.array([200.0, 100.0, 60.0]))
    s = Settings(horizon=10)
    lazy = solve_single_goal(p, s, SolverOptions())
    full = solve(build_single_goal(p, s))
    assert lazy.iterations >= 2 and lazy.status == full.status == SolveStatus.OPTIMAL
    assert lazy.objective == pytest.approx(full.objective, abs=2e-2)   # within the gap (0.01)


def test_the_arrival_search_finds_what_the_relaxed_arrival_hides():
    # 31 ft/s, 86 ft from the goal, 31 degrees off its bearing (the speed benchmark's
    # instance 23, its vehicle DISTINCT): with the cruise limit at every step the plan
    # arrives at step 8; with the hover limit below vlim no plan arrives within 8 steps.
    # The search proves arrivals 1-8 impossible (or dearer) and returns the full model's
    # optimum, which has no arrival
    x0 = start(100.0, (27.7633, -13.2558))
    p, s = SingleGoal(DISTINCT, x0, np.array([46.868, -72.518, 65.335])), Settings(horizon=8)
    relaxed = build_single_goal(p, s, lazy_steps=())
    assert extract(relaxed, solve_model(relaxed.model)).arrival_step == 8
    found = solve_single_goal(p, s, SolverOptions())
    full = solve(build_single_goal(p, s, lazy_steps=tuple(range(1, 9))))
    assert found.status == full.status == SolveStatus.OPTIMAL
    assert found.arrival_step is None and full.arrival_step is None
    assert found.objective == pytest.approx(full.objective, rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_two_waypoint_warm_start_is_a_feasible_assignment_and_keeps_the_optimum(seed):
    # any inputs complete to an assignment every row and bound accepts, whichever of the
    # waypoints they reach; the optimum's own inputs complete to the optimum's objective
    from ctgplan.planner.milp.multi_waypoint import complete_multi_waypoint

    rng = np.random.default_rng(seed)
    x0 = start(100.0, tuple(rng.uniform(-40, 40, 2)))
    goals = np.array([[*rng.uniform(-300, 300, 2), 100.0], [*rng.uniform(-600, 600, 2), 110.0]])
    p = MultiWaypoint(RENEGADE, x0, goals, margin_h_ft=5, margin_z_ft=5)
    s = Settings(horizon=15)
    f = build_multi_waypoint(p, s)
    cold = solve(f)
    assert cold.status == SolveStatus.OPTIMAL
    for inputs in (rng.uniform(-8, 8, (15, 3)), np.zeros((15, 3)), cold.inputs):
        assert f.model.violations(complete_multi_waypoint(p, s, f, inputs), 1e-5) == []
    best = complete_multi_waypoint(p, s, f, cold.inputs)
    assert f.model.objective(best) / f.scale == pytest.approx(cold.objective, rel=1e-6)
    warm = solve_model(f.model, hint=complete_multi_waypoint(p, s, f, rng.uniform(-3, 3, (15, 3))))
    assert warm.status == SolveStatus.OPTIMAL and warm.hinted
    assert warm.objective == pytest.approx(cold.objective * f.scale, rel=1e-6, abs=1e-4)


def test_a_two_waypoint_receding_run_has_highs_optimum_at_every_step():
    # a receding-horizon run through two waypoints, where some SCIP releases stop on
    # "unresolved numerical troubles in LP" and drop their incumbent: every step
    # ends optimal, with HiGHS's optimum
    rng = np.random.default_rng(0)
    goals = np.array([[rng.uniform(300, 700), rng.uniform(-300, 300), 100.0],
                      [rng.uniform(900, 1300), rng.uniform(-500, 500), 120.0]])
    x, s = start(100.0), Settings(horizon=15)
    for _ in range(7):
        f = build_multi_waypoint(MultiWaypoint(RENEGADE, x, goals, 0.6 * RENEGADE.max_speed_h_fps,
                                               5.0, 5.0), s)
        r = solve_model(f.model, SolverOptions(time_limit_s=3.0))
        assert r.status == SolveStatus.OPTIMAL, r.message
        highs = solve_model(f.model, SolverOptions("highs", time_limit_s=3.0))
        assert r.objective == pytest.approx(highs.objective, rel=1e-6)
        plan = extract(f, r)
        x = RENEGADE.step(x, plan.inputs[0], bool(plan.hover[0]))


def test_a_scip_solve_that_stops_early_without_a_plan_is_solved_again_with_its_scaling(monkeypatch):
    from ctgplan.planner.milp import solve as solve_mod

    f = build_multi_waypoint(MultiWaypoint(RENEGADE, start(100.0), np.array([[500.0, 0.0, 100.0],
                                           [1000.0, 300.0, 120.0]]), 50.0, 5.0, 5.0), Settings(horizon=8))
    real = solve_mod._solve_model_builder
    seen = []

    def first_fails(model, o, hint):
        seen.append(model.scip_settings)
        if len(seen) == 1:
            return SolveStatus.NO_SOLUTION, None, None, "numerical trouble: LP", False
        return real(model, o, hint)

    monkeypatch.setattr(solve_mod, "_solve_model_builder", first_fails)
    r = solve_model(f.model, SolverOptions(time_limit_s=3.0))
    assert r.status == SolveStatus.OPTIMAL
    assert solve_mod.RESCUE_SCALING in seen[1] and solve_mod.RESCUE_SCALING not in seen[0]
    assert "solved again with 'lp/scaling = 2'" in r.message
    cold = solve_model(f.model, SolverOptions("highs", time_limit_s=3.0))
    assert r.objective == pytest.approx(cold.objective, rel=1e-6)


def test_fixing_the_arrival_sets_timebin_once_or_from_then_on():
    from ctgplan.planner.milp.lazy_modes import fix_arrival

    for stay, want in ((False, [0, 0, 0, 1, 0, 0]), (True, [0, 0, 0, 1, 1, 1])):
        p = SingleGoal(DISTINCT, start(50), np.array([20.0, 10.0, 50.0]), stay=stay)
        f = build_single_goal(p, Settings(horizon=5), lazy_steps=())
        tb = f.model.indices("TimeBin")
        g = fix_arrival(f, 3, stay)
        assert g is not None and list(g.model.lb[tb]) == want == list(g.model.ub[tb])
        none = fix_arrival(f, None, stay)
        assert none is not None and not none.model.ub[tb].any()
        assert f.model.ub[tb].any()                       # the original is left as it was
    far = SingleGoal(DISTINCT, start(50), np.array([2000.0, 0.0, 50.0]))
    f = build_single_goal(far, Settings(horizon=5), lazy_steps=())
    assert fix_arrival(f, 2, False) is None               # out of reach: ruled out already


def test_hover_arrival_stays_and_ends_at_rest():
    p = SingleGoal(RENEGADE, start(10, (20.0, 0.0)), np.array([150.0, 0.0, 10.0]), margin_h_ft=3,
                   margin_z_ft=3, stay=True)
    plan = solve(build_single_goal(p, Settings(horizon=15)))
    t = plan.arrival_step
    assert t is not None
    d = np.array([polygon_norm(*(s[:2] - [150, 0]), 16) for s in plan.states[t:]])
    assert (d <= 3 + 1e-6).all()
    assert np.linalg.norm(plan.states[-1, 3:6]) < 3.0


def test_a_hover_in_a_steady_push_holds_its_goal_when_the_plan_knows_the_push():
    # a 1.5 ft/s^2 push north (a 15 ft/s wind at 0.1/s drag), at rest on the goal: the plan
    # of the model with the push holds the goal (margin 1 ft) by leaning against it; flown
    # by a truth with the push, it stays there.
    # The thesis's model (no push) plans to sit still, and the same truth carries the
    # vehicle d t^2 / 2 = 0.75 ft downwind in the first second and 12 ft by the fourth
    push = np.array([1.5, 0.0])
    truth = RENEGADE.with_disturbance(push)
    x0 = start(10)
    goal = np.array([0.0, 0.0, 10.0])
    for model, held in ((truth, True), (RENEGADE, False)):
        p = SingleGoal(model, x0, goal, margin_h_ft=1, margin_z_ft=1, stay=True)
        plan = solve(build_single_goal(p, Settings(horizon=10)))
        assert plan.ok and plan.arrival_step == 0
        assert_dynamics(model, plan)
        flown = truth.simulate(x0, plan.inputs, plan.hover)
        off = np.hypot(flown[:, 0], flown[:, 1])
        if held:
            assert off.max() <= 1.0 + 1e-5 and plan.states[1:, 6].mean() < -1.0
        else:
            assert off[1] == pytest.approx(0.75, abs=1e-6) and off[4] > 10.0


def test_move_suppression_prices_command_changes_from_the_flown_command():
    # re-centring from 4 ft off at rest while +6 ft/s^2 east is being commanded
    x0 = start(10)
    prev = np.array([0.0, 6.0, 0.0])
    base = dict(margin_h_ft=10, margin_z_ft=5, stay=True, prev_input=prev)
    goal = np.array([0.0, -4.0, 10.0])
    plans = {}
    for w in (0.0, 1.0, 30.0):
        p = SingleGoal(RENEGADE, x0, goal, input_rate_weight=w, **base)
        f = build_single_goal(p, Settings(horizon=15))
        plan = solve(f)
        assert plan.status == SolveStatus.OPTIMAL
        du = np.abs(np.diff(np.vstack([prev, plan.inputs]), axis=0)).sum()
        if w:   # the term is exactly sum |u[t] - u[t-1]|, u[-1] the flown command
            assert plan.terms["durate"] == pytest.approx(w * du, rel=1e-6, abs=1e-6)
            # a re-simulated plan completes into a feasible warm start
            x = complete_single_goal(p, Settings(horizon=15), f, plan.inputs)
            assert f.model.violations(x, 1e-5) == []
        plans[w] = (du, plan)
    # more weight never buys more command changes (w1 < w2 -> du(w1) >= du(w2))
    assert plans[0.0][0] >= plans[1.0][0] - 1e-6 >= plans[30.0][0] - 2e-6
    # and the dead-beat flip of the thesis objective goes: it jumps at once from +6
    # to a full reversal; the suppressed plan starts from the flown command
    assert abs(plans[0.0][1].inputs[0, 1] - 6.0) > 6.0
    assert abs(plans[30.0][1].inputs[0, 1] - 6.0) < abs(plans[0.0][1].inputs[0, 1] - 6.0)


def test_obstacle_baseline_goes_around_a_building():
    wall = Building("W", 100, 0, 10, 120, 200, 0)
    p = SingleGoal(VEH, start(10), np.array([200.0, 0.0, 10.0]))
    plan = solve(build_baseline(p, [building_faces(wall)], Settings(horizon=20)), time_limit_s=60)
    assert plan.ok and plan.n_binaries > 20 * 5
    pts = plan.states[:, :2]
    inside = (np.abs(pts[:, 0] - 100) < 5) & (np.abs(pts[:, 1]) < 60)
    assert not inside.any()


def test_every_solver_gives_a_typed_result():
    p = SingleGoal(VEH, start(), np.array([40.0, 0.0, 10.0]))
    f = build_single_goal(p, Settings(horizon=10))
    ref = solve_model(f.model, SolverOptions("scip"))
    for name in ("highs", "cbc", "cp-sat"):
        r = solve_model(f.model, SolverOptions(name, time_limit_s=20))
        assert isinstance(r.status, SolveStatus)
        if r.status == SolveStatus.OPTIMAL:
            assert r.objective == pytest.approx(ref.objective, abs=1e-3)
        if name == "cp-sat":        # rejects continuous variables, and says so
            assert r.status == SolveStatus.ABNORMAL and "continuous" in r.message
        else:
            assert r.status == SolveStatus.OPTIMAL
    bad = solve_model(f.model, SolverOptions("gurobi"))
    assert bad.status == SolveStatus.ABNORMAL and "unknown solver" in bad.message


@pytest.mark.parametrize("seed", range(4))
def test_highs_solves_moving_starts_to_scips_optimum(seed):
    # HiGHS 1.12 at its default MIP feasibility tolerance ended 27 of the speed benchmark's 30
    # single-goal benchmark models in "Solve error" (a start moving at up to 60 ft/s,
    # goals 50-600 ft away): these are such starts
    rng = np.random.default_rng(seed)
    heading = rng.uniform(0, 2 * np.pi)
    x0 = start(100.0, tuple(rng.uniform(10, 60) * np.array([np.cos(heading), np.sin(heading)])))
    goal = np.array([*rng.uniform(-400, 400, 2), 100.0 + rng.uniform(-40, 40)])
    f = build_single_goal(SingleGoal(RENEGADE, x0, goal), Settings(horizon=15))
    scip, highs = solve_model(f.model), solve_model(f.model, SolverOptions("highs"))
    assert scip.status == highs.status == SolveStatus.OPTIMAL, highs.message
    assert highs.objective == pytest.approx(scip.objective, rel=1e-6)


def test_primal_heuristics_off_is_a_valid_scip_setting_with_the_same_optimum():
    # every name in SCIP_HEURISTICS must be a SCIP parameter: an unknown one would turn every
    # solve into INVALID_SOLVER_PARAMETERS (ABNORMAL); the optimum is the same either way
    from dataclasses import replace
    p = SingleGoal(DISTINCT, start(10, (30, 0)), np.array([300.0, 100.0, 20.0]))
    f = build_single_goal(p, Settings(horizon=12))
    assert f.model.primal_heuristics is False            # the fast single goal turns them off
    on = solve_model(replace(f.model, primal_heuristics=True))
    off = solve_model(f.model)
    assert on.status == off.status == SolveStatus.OPTIMAL
    assert off.objective == pytest.approx(on.objective, rel=1e-7, abs=1e-6)
    assert build_single_goal(p, Settings(horizon=12, fast=False)).model.primal_heuristics


def test_infeasible_and_no_solution_are_statuses_not_exceptions():
    from dataclasses import replace
    p = SingleGoal(VEH, start(), np.array([40.0, 0.0, 10.0]))
    f = build_single_goal(p, Settings(horizon=10))
    m = f.model
    lo = m.row_lo.copy()
    lo[0] = m.row_hi[0] + 1.0          # init row: lo > hi
    r = solve_model(replace(m, row_lo=lo))
    assert r.status in (SolveStatus.INFEASIBLE, SolveStatus.ABNORMAL) and r.x is None
    tiny = solve_model(build_single_goal(SingleGoal(DISTINCT, start(10, (30, 0)),
                                                    np.array([500.0, 300.0, 50.0])),
                                         Settings(horizon=20)).model,
                       SolverOptions(node_limit=1, time_limit_s=5))
    # a node limit hit is a status, with an incumbent (checked feasible) or without one
    assert tiny.status in (SolveStatus.OPTIMAL, SolveStatus.FEASIBLE, SolveStatus.NO_SOLUTION)
    if tiny.status.has_solution:
        model = build_single_goal(SingleGoal(DISTINCT, start(10, (30, 0)), np.array([500.0, 300.0, 50.0])),
                                  Settings(horizon=20)).model
        assert tiny.x is not None and model.violations(tiny.x, 1e-5) == []
    else:
        assert tiny.x is None


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vn=st.floats(-40, 40), ve=st.floats(-40, 40), dn=st.floats(-600, 600),
       de=st.floats(-600, 600), dz=st.floats(-40, 40), distinct=st.booleans())
def test_plans_obey_dynamics_limits_and_modes(vn, ve, dn, de, dz, distinct):
    vehicle = DISTINCT if distinct else RENEGADE
    assume(np.hypot(vn, ve) <= vehicle.max_speed_h_fps * 0.95)
    p = SingleGoal(vehicle, start(50, (vn, ve)), np.array([dn, de, 50 + dz]))
    s = Settings(horizon=6 if distinct else 10)
    f = build_single_goal(p, s)
    plan = solve_single_goal(p, s, SolverOptions())
    assert plan.ok
    assert_dynamics(vehicle, plan)
    x = plan.states
    # start inside the limits -> the soft limits hold at every step
    assert (polygon_norm(x[:, 3], x[:, 4], 16) <= vehicle.max_speed_h_fps + 1e-4).all()
    assert (x[:, 5] <= vehicle.max_speed_z_fps + 1e-4).all()
    assert (x[:, 5] >= vehicle.min_speed_z_fps - 1e-4).all()
    assert (x[:, 8] <= vehicle.max_accel_z_fps2 + 1e-4).all()
    if plan.hover is not None:
        # HovBin = 1 exactly when the polygon speed is at most vlim (either mode on the boundary)
        speed = polygon_norm(x[:, 3], x[:, 4], 16)
        assert (speed[plan.hover] <= vehicle.vlim_fps + 1e-3).all()
        assert (speed[~plan.hover] >= vehicle.vlim_fps - 1e-3).all()
        lim = np.where(plan.hover, vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)
        assert (polygon_norm(x[:, 6], x[:, 7], 16) <= lim + 1e-4).all()
    # the warm-start completion of the plan's own inputs is feasible and as good
    hint = complete_single_goal(p, s, f, plan.inputs)
    assert f.model.violations(hint, 1e-5) == []
    assert f.model.objective(hint) / f.scale <= plan.objective * (1 + 1e-6) + 1e-3


def test_fast_and_as_written_agree_for_waypoints_and_contour():
    p = MultiWaypoint(VEH, start(10, (3, 2)), np.array([[12, 8, 10], [20, 0, 11.0]]),
                      margin_h_ft=0.5, margin_z_ft=0.5)
    fast = solve(build_multi_waypoint(p, Settings(horizon=7)))
    slow = solve(build_multi_waypoint(p, Settings(horizon=7, fast=False)), absolute_gap=1e-2,
                 time_limit_s=60)
    assert slow.status == fast.status == SolveStatus.OPTIMAL
    assert fast.arrival_steps == slow.arrival_steps == (4, 7)
    assert fast.objective == pytest.approx(slow.objective, abs=2e-2)
    veh2 = VehicleModel.from_params(THESIS, MilpParams(), axes=2)
    w, zf = np.arange(0, 101, 20.0), np.array([10, 15, 5, 12.5, 20, 15.0])
    c = Contour(veh2, np.array([0.0, 30, 5, 0, 0, 0]), np.array([40, 25.0]), w, zf, 20, 2, 1,
                margin_w_ft=1, margin_z_ft=2)
    fast = solve(build_contour(c, Settings(horizon=6)))
    slow = solve(build_contour(c, Settings(horizon=6, fast=False)), absolute_gap=1e-2,
                 time_limit_s=60)
    assert slow.status == fast.status == SolveStatus.OPTIMAL
    assert fast.objective == pytest.approx(slow.objective, abs=2e-2)


def test_the_arrival_search_out_of_budget_returns_a_true_feasible_plan():
    # a budget of 2 solves (a deterministic work limit): the search stops there on any
    # machine. With the closed loop's hint (here: hold still) or the relaxed plan found so far
    # there is a plan to price: a true feasible solution of the full model at its true cost,
    # never labelled optimal
    p = SingleGoal(DISTINCT, start(50), np.array([200.0, 100.0, 60.0]))
    s = Settings(horizon=10)
    full = build_single_goal(p, s)
    runs = {}
    for name, hint in (("hold", np.zeros((s.horizon, 3))), ("cold", None)):
        plan = solve_single_goal(p, s, SolverOptions(search_solves=2), hint)
        assert plan.status == SolveStatus.FEASIBLE and plan.iterations == 2
        assert "budget of 2 solves spent" in plan.message and "wall-clock" not in plan.message
        x = complete_single_goal(p, s, full, plan.inputs)
        assert full.model.violations(x, 1e-5) == []
        assert full.model.objective(x) / full.scale == pytest.approx(plan.objective, rel=1e-9)
        runs[name] = plan
    again = solve_single_goal(p, s, SolverOptions(search_solves=2), None)
    np.testing.assert_array_equal(again.inputs, runs["cold"].inputs)      # the same, every time


def test_out_of_budget_keeps_a_better_hint_than_the_relaxed_plan():
    # closed loop gives the previous plan as a hint: when the search runs out of its budget
    # the plan returned is the cheaper of that hint and the relaxed plan, both priced
    p = SingleGoal(DISTINCT, start(50), np.array([200.0, 100.0, 60.0]))
    s = Settings(horizon=10)
    best = solve_single_goal(p, s, SolverOptions(time_limit_s=60))
    assert best.status == SolveStatus.OPTIMAL and best.iterations > 2
    cold = solve_single_goal(p, s, SolverOptions(search_solves=2))
    hinted = solve_single_goal(p, s, SolverOptions(search_solves=2), best.inputs)
    assert hinted.status == SolveStatus.FEASIBLE and "the hint" in hinted.message
    assert hinted.objective == pytest.approx(best.objective, abs=1e-3)
    # the relaxed plan, cut to the hover limit where it is slow, arrives later
    assert cold.status == SolveStatus.FEASIBLE and "the last relaxed plan" in cold.message
    assert cold.objective > best.objective + 1.0


def test_a_corridor_keeps_the_plan_near_the_sight_line_and_its_hint_is_feasible():
    # a goal 600 ft north of a vehicle flying east at 20 ft/s: free, the plan swings 97 ft
    # east while it turns; in a corridor 60 ft either side of the line to the goal every
    # planned position stays within 60 ft of it, at no cost in arrival; 45 ft costs the
    # arrival inside the horizon but is still flown without slack; 35 ft cannot be met
    # (braking 20 ft/s after the lag takes more): the slack says by how much
    s = Settings(horizon=15)
    x0 = start(100.0, (0.0, 20.0))
    goal = np.array([600.0, 0.0, 100.0])

    def plan(width=None):
        corridor = None if width is None else (np.array([[0.0, 1.0], [0.0, -1.0]]),
                                                   np.array([width, width]))
        p = SingleGoal(RENEGADE, x0, goal, 80.0, 5.0, 2.0, corridor=corridor)
        return p, solve_single_goal(p, s, SolverOptions())

    _, free = plan()
    assert free.ok and np.abs(free.states[1:, 1]).max() > 90.0 and free.arrival_step == 15
    for width, arrival in ((60.0, 15), (45.0, None)):
        p, kept = plan(width)
        assert np.abs(kept.states[1:, 1]).max() <= width + 1e-4, width
        assert kept.terms["crerr"] < 1e-3 and kept.arrival_step == arrival
    p, tight = plan(35.0)
    excess = np.abs(tight.states[1:, 1]).max() - 35.0
    assert excess > 1.0 and tight.terms["crerr"] > 0
    # the warm-start completion of a corridor plan is feasible and as good
    f = build_single_goal(p, s)
    hint = complete_single_goal(p, s, f, tight.inputs)
    assert f.model.violations(hint, 1e-5) == []
    assert f.model.objective(hint) / f.scale <= tight.objective * (1 + 1e-6) + 1e-3


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vw=st.floats(0, 60), dz=st.floats(-80, 80), stay=st.booleans(), center=st.booleans(),
       seed=st.integers(0, 10**6))
def test_contour_warm_start_is_a_feasible_assignment_and_keeps_the_optimum(vw, dz, stay, center, seed):
    # any input sequence completes to an assignment every row and bound accepts (the
    # hint is then a true incumbent); the hinted solve has the cold one's optimum
    from ctgplan.planner.milp.contour import complete_contour

    rng = np.random.default_rng(seed)
    veh2 = VehicleModel.from_params(VehicleParams(), MilpParams(), axes=2)
    w = np.linspace(0, 1200, 7)
    zf = np.cumsum(rng.uniform(-60, 60, 7)) + 500
    x0 = np.array([0.0, zf[0] + 150 + dz, vw, rng.uniform(-5, 5), 0, 0])
    p = Contour(veh2, x0, np.array([900.0, np.interp(900, w, zf) + 150]), w, zf, 150, 25, 15,
                margin_w_ft=10, margin_z_ft=10, stay=stay, center_weight=1.0 if center else 0.0)
    s = Settings(horizon=12)
    f = build_contour(p, s)
    for inputs in (rng.uniform(-8, 8, (12, 2)), np.zeros((12, 2))):
        x = complete_contour(p, s, f, inputs)
        assert f.model.violations(x, tol=1e-5) == []
    cold = solve_model(f.model)
    warm = solve_model(f.model, hint=complete_contour(p, s, f, rng.uniform(-3, 3, (12, 2))))
    assert cold.status == warm.status == SolveStatus.OPTIMAL and warm.hinted
    assert warm.objective == pytest.approx(cold.objective, rel=1e-6, abs=1e-4)


def inside(region, pts):
    """Per point, whether it lies in the convex region (normals, offsets)."""
    return np.all(pts @ region[0].T <= region[1] + 1e-4, axis=1)


def assert_completion_is_feasible_and_as_good(p: SingleGoal, s: Settings, plan) -> None:
    """The warm-start completion of ``plan``'s inputs: every row holds, the objective no worse."""
    f = build_single_goal(p, s)
    hint = complete_single_goal(p, s, f, plan.inputs)
    assert f.model.violations(hint, 1e-5) == []
    assert f.model.objective(hint) / f.scale <= plan.objective * (1 + 1e-6) + 1e-3


def test_a_corridor_pair_turns_the_corner_inside_the_two_streets_and_its_hint_is_feasible():
    # an L of two streets 30 ft wide (after the clearance): north along east = 0, then east
    # along north = 300; the goal 500 ft down the second. With the first street alone the
    # plan stops at its end (no slack paid); with the pair it turns into the second, every
    # position and every way between two positions inside one street
    s = Settings(horizon=15)
    x0 = start(100.0, (30.0, 0.0))
    goal = np.array([300.0, 500.0, 100.0])
    north_street = (np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0]]), np.array([15.0, 15.0, 315.0]))
    east_street = (np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]]), np.array([315.0, -285.0, 15.0]))

    alone = solve_single_goal(SingleGoal(RENEGADE, x0, goal, 80.0, 5.0, 2.0, corridor=north_street),
                              s, SolverOptions())
    assert alone.ok and alone.terms["crerr"] < 1e-3
    assert np.all(inside(north_street, alone.states[1:, :2]))
    p = SingleGoal(RENEGADE, x0, goal, 80.0, 5.0, 2.0, corridor=north_street,
                   corridor_after=(east_street,))
    turned = solve_single_goal(p, s, SolverOptions())
    assert turned.ok and turned.terms["crerr"] < 1e-3
    pts = turned.states[:, :2]
    assert pts[-1, 1] > 100.0 and alone.states[-1, 1] < 16.0
    both = [np.all(inside(r, pts[t:t + 2])) for t in range(len(pts) - 1)
            for r in (north_street, east_street)]
    assert all(both[2 * t] or both[2 * t + 1] for t in range(len(pts) - 1))
    assert turned.objective < alone.objective
    # the warm-start completion finds the binaries: feasible and as good
    assert_completion_is_feasible_and_as_good(p, s, turned)


def test_a_corridor_chain_turns_two_corners_in_order_and_its_hint_is_feasible():
    # a staircase of three streets 30 ft wide: north along east = 0 to north = 215, east along
    # north = 200 to east = 165, north again along east = 150; the goal far up the third.
    # With the first two streets the plan stops at the end of the second; with all three it
    # turns both corners, every way between two positions inside one street, the streets in
    # order (never back)
    s = Settings(horizon=20)
    x0 = start(100.0, (30.0, 0.0))
    goal = np.array([700.0, 150.0, 100.0])
    first = (np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0]]), np.array([15.0, 15.0, 215.0]))
    second = (np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]),
              np.array([215.0, -185.0, 165.0, 15.0]))
    third = (np.array([[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0]]), np.array([165.0, -135.0, -185.0]))
    streets = [first, second, third]

    two = solve_single_goal(SingleGoal(RENEGADE, x0, goal, 80.0, 5.0, 2.0, corridor=first,
                                       corridor_after=(second,)), s, SolverOptions())
    p = SingleGoal(RENEGADE, x0, goal, 80.0, 5.0, 2.0, corridor=first, corridor_after=(second, third))
    three = solve_single_goal(p, s, SolverOptions())
    assert two.ok and three.ok and two.terms["crerr"] < 1e-3 and three.terms["crerr"] < 1e-3
    assert two.states[-1, 0] < 216.0 and three.states[-1, 0] > 350.0
    pts = three.states[:, :2]
    # a street per way, never going back: the first street's ways, the second's, the third's
    stage, seen = 0, set()
    for t in range(len(pts) - 1):
        ways = [j for j, r in enumerate(streets) if j >= stage and np.all(inside(r, pts[t:t + 2]))]
        assert ways, t
        stage = min(ways)
        seen.add(stage)
    assert seen == {0, 1, 2}
    assert three.objective < two.objective
    assert_completion_is_feasible_and_as_good(p, s, three)


def test_the_chain_completion_picks_the_least_excess_stages():
    # positions along a line through three unit boxes; the DP picks stage 0, 1, 2 in order
    # where each position lies, and a position outside all pays its least excess
    from ctgplan.planner.milp.blocks import corridor_chain_excess

    def box(lo, hi):
        return (np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]),
                np.array([hi, -lo, 1.0, 1.0]))
    regions = [box(0, 2), box(1, 4), box(3, 6)]
    pos = np.array([[0.0, 0], [1.5, 0], [3.5, 0], [5.0, 0], [7.0, 0]])
    exc, w = corridor_chain_excess(regions, pos, 0)
    np.testing.assert_allclose(exc, [0, 0, 0, 0, 1.0])
    assert (np.diff(w, axis=1) >= 0).all() and (w[1] <= w[0]).all()     # stages never fall
    assert w[:, 0].sum() == 0 and w[:, -1].sum() == 2                    # from the first to the last
    # the stage never goes back: a position back in the first box after the third pays
    # (0 -> 5 -> 0.5: staying in the first box pays 3 at 5, as does any rise, and 0 after)
    exc, _ = corridor_chain_excess(regions, np.array([[0.0, 0], [5.0, 0], [0.5, 0]]), 0)
    np.testing.assert_allclose(exc, [0, 3.0, 0])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 4), h=st.integers(1, 5),
       start_stage=st.integers(0, 3))
def test_the_chain_completion_is_the_least_excess_over_every_stage_sequence(seed, n, h, start_stage):
    # the dynamic programme against brute force: every stage sequence that never falls and
    # starts at most at start_stage; the excess of a step is the worse of its two stages'
    import itertools

    from ctgplan.planner.milp.blocks import corridor_chain_excess, corridor_excess

    rng = np.random.default_rng(seed)
    regions = []
    for _ in range(n):
        lo = rng.uniform(-10, 10, 2)
        hi = lo + rng.uniform(1, 10, 2)
        regions.append((np.array([[1.0, 0], [-1.0, 0], [0, 1.0], [0, -1.0]]),
                        np.array([hi[0], -lo[0], hi[1], -lo[1]])))
    pos = rng.uniform(-12, 22, (h + 1, 2))
    start_stage = min(start_stage, n - 1)
    e = np.array([corridor_excess(r, pos) for r in regions])
    best = min(sum(max(e[s[t - 1], t], e[s[t], t]) for t in range(1, h + 1))
               for s in itertools.product(range(n), repeat=h + 1)
               if s[0] <= start_stage and all(a <= b for a, b in zip(s, s[1:], strict=False)))
    exc, w = corridor_chain_excess(regions, pos, start_stage)
    assert exc.sum() == pytest.approx(best, abs=1e-9)
    stage = w.sum(axis=0).astype(int)
    assert stage[0] <= start_stage and (np.diff(stage) >= 0).all()
    np.testing.assert_allclose(exc[1:], np.maximum(e[stage[:-1], np.arange(1, h + 1)],
                                                   e[stage[1:], np.arange(1, h + 1)]))


def test_a_solve_the_clock_stops_says_so_and_one_the_node_limit_stops_does_not():
    from ctgplan.planner.milp.solve import wall_limited
    from ctgplan.reports.analysis.summary import wall_limited_solves

    goals = np.array([[500.0, 200.0, 100.0], [1000.0, -300.0, 120.0]])
    f = build_multi_waypoint(MultiWaypoint(RENEGADE, start(100.0), goals, 60.0, 5.0, 5.0),
                             Settings(horizon=15))
    clock = solve_model(f.model, SolverOptions(time_limit_s=0.001, node_limit=10**9))
    assert clock.status != SolveStatus.OPTIMAL and wall_limited(clock.message), clock
    nodes = solve_model(f.model, SolverOptions(time_limit_s=60.0, node_limit=1))
    assert nodes.wall_time_s < 0.95 * 60.0 and not wall_limited(nodes.message)
    steps = [{"t_s": 0.0, "solves": [{"status": "feasible", "message": clock.message},
                                     {"status": "feasible", "message": nodes.message}]},
             {"t_s": 1.0, "solves": [{"status": "optimal", "message": ""}]}]
    assert wall_limited_solves(steps) == 1
