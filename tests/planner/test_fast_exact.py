"""The fast builds are exact: same optimum as the models as written, on instances that need slack.

Every tightening of a fast build (variable boxes, big-Ms per row, the terrain
fit's height bounds) must hold for any weights and any start state. The
instances here start outside the limits (too fast, climbing too fast,
accelerating beyond the limit), so the soft limits' slacks are in the optimum,
which is where a box derived from "exceeding a limit never pays" would cut it
off. The terrain fit is checked against an exact reference: every choice of
slope-change points solved as an LP with scipy.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from ctgplan.missions.params import MilpParams
from ctgplan.planner.milp.contour import Contour, build_contour
from ctgplan.planner.milp.formulation import Settings
from ctgplan.planner.milp.multi_waypoint import MultiWaypoint, build_multi_waypoint
from ctgplan.planner.milp.single_goal import SingleGoal, build_single_goal, solve_single_goal
from ctgplan.planner.milp.solve import SolverOptions, SolveStatus, solve_model
from ctgplan.planner.milp.terrain_fit import TerrainFit, build_terrain_fit, tent_objective
from ctgplan.planner.vehicle import VehicleModel

from .test_formulations import DISTINCT, THESIS, VEH, solve, start

VEH2 = VehicleModel.from_params(THESIS, MilpParams(), axes=2)
PROPERTY = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def outside_limits(vehicle: VehicleModel, over: float, heading: float, vz_over: float,
                   accel: float) -> np.ndarray:
    """A start state beyond the speed, vertical-speed and acceleration limits."""
    x0 = start(10.0)
    speed = vehicle.max_speed_h_fps * over
    x0[3:5] = speed * np.cos(heading), speed * np.sin(heading)
    x0[5] = np.sign(vz_over) * vehicle.max_speed_z_fps * (1 + abs(vz_over))
    x0[6] = accel * vehicle.cruise.max_accel_h_fps2
    return x0


def agree(fast_build, slow_build) -> None:
    slow = solve(slow_build, absolute_gap=1e-3, relative_gap=1e-9, time_limit_s=120)
    fast = solve(fast_build, absolute_gap=1e-3, relative_gap=1e-9)
    assert slow.status == SolveStatus.OPTIMAL and fast.status == SolveStatus.OPTIMAL
    assert_exact(fast.objective, slow.objective)


def assert_exact(fast: float, slow: float) -> None:
    """The fast optimum is never worse (no optimum cut off), and equal up to the numerics.

    The slacks carry weights of 1e5-1e6 (K x 100, K x 1000); SCIP's feasibility
    tolerance of 1e-6 on them moves an objective by up to about 1e-6 of itself
    either way, so "equal" is 1e-5 relative.
    """
    assert fast <= slow * (1 + 1e-6) + 1e-2
    assert fast == pytest.approx(slow, rel=1e-5, abs=1e-2)


starts = dict(over=st.floats(1.05, 1.6), heading=st.floats(0, 2 * np.pi),
              vz_over=st.floats(-1.0, 1.0).filter(lambda v: abs(v) > 0.05),
              accel=st.floats(-1.5, 1.5))


# an estimated disturbance (the wind's push) the plan carries: up to 60 % of the
# acceleration limit, from any side (None: the thesis's model)
pushes = st.one_of(st.none(), st.tuples(st.floats(0.05, 0.6), st.floats(0, 2 * np.pi)))


def pushed(vehicle: VehicleModel, push: tuple[float, float] | None) -> VehicleModel:
    if push is None:
        return vehicle
    share, heading = push
    a = share * min(vehicle.hover.max_accel_h_fps2, vehicle.cruise.max_accel_h_fps2)
    return vehicle.with_disturbance(a * np.array([np.cos(heading), np.sin(heading)]))


@PROPERTY
@given(**starts, dn=st.floats(-80, 80), de=st.floats(-80, 80), distinct=st.booleans(),
       limits=st.sampled_from(["physical", "thesis"]), push=pushes)
def test_single_goal_fast_is_exact_from_outside_the_limits(over, heading, vz_over, accel, dn, de,
                                                           distinct, limits, push):
    vehicle = pushed(DISTINCT if distinct else VEH, push)
    p = SingleGoal(vehicle, outside_limits(vehicle, over, heading, vz_over, accel),
                   np.array([dn, de, 12.0]))
    fast = solve_single_goal(p, Settings(horizon=5, limits=limits),
                             SolverOptions(absolute_gap=1e-3, relative_gap=1e-9))
    slow = solve(build_single_goal(p, Settings(horizon=5, fast=False, limits=limits)),
                 absolute_gap=1e-3, relative_gap=1e-9, time_limit_s=120)
    assert slow.status == SolveStatus.OPTIMAL and fast.status == SolveStatus.OPTIMAL
    assert fast.objective > 1e3                       # the slacks are in the optimum
    assert_exact(fast.objective, slow.objective)


@PROPERTY
@given(**starts, bound=st.floats(0.4, 1.0), limits=st.sampled_from(["physical", "thesis"]),
       push=pushes)
def test_two_waypoint_fast_is_exact_from_outside_the_limits(over, heading, vz_over, accel, bound,
                                                            limits, push):
    # a speed bound below the start speed: the plan must choose between slacks
    veh = pushed(VEH, push)
    p = MultiWaypoint(veh, outside_limits(VEH, over, heading, vz_over, accel),
                      np.array([[40, 30, 10], [60, -20, 12.0]]),
                      max_speed_h_fps=bound * VEH.max_speed_h_fps, margin_h_ft=1, margin_z_ft=1)
    agree(build_multi_waypoint(p, Settings(horizon=6, limits=limits)),
          build_multi_waypoint(p, Settings(horizon=6, fast=False, limits=limits)))


@PROPERTY
@given(over=st.floats(1.05, 1.6), vz_over=st.floats(-1.0, 1.0).filter(lambda v: abs(v) > 0.05),
       bound=st.floats(0.4, 1.0), seed=st.integers(0, 2**16), center=st.sampled_from([0.0, 1.0]))
def test_contour_fast_is_exact_from_outside_the_limits(over, vz_over, bound, seed, center):
    rng = np.random.default_rng(seed)
    w = np.r_[0.0, np.cumsum(rng.uniform(10, 40, 4))]
    z = rng.uniform(0, 15, len(w))
    x0 = np.array([0.0, z[0] + 20, VEH2.max_speed_h_fps * over,
                   np.sign(vz_over) * VEH2.max_speed_z_fps * (1 + abs(vz_over)), 0, 0])
    c = Contour(VEH2, x0, np.array([w[-1] * 0.8, z[-1] + 20]), w, z, 20, 2, 1,
                max_speed_h_fps=bound * VEH2.max_speed_h_fps, margin_w_ft=1, margin_z_ft=2,
                center_weight=center)
    agree(build_contour(c, Settings(horizon=6)), build_contour(c, Settings(horizon=6, fast=False)))


@PROPERTY
@given(dz=st.floats(-60, 120), w0=st.floats(-40, 150), vw=st.floats(-10, 30),
       seed=st.integers(0, 2**16))
def test_contour_incremental_reference_is_exact_off_the_band_and_off_the_ends(dz, w0, vw, seed):
    # the fast build locates the reference by the incremental method, the as-written one by
    # eqs. 3.36-3.46: the same optimum from far above or below the band (slack in every
    # step) and from before the first or beyond the last model point (the flat ends)
    rng = np.random.default_rng(seed)
    w = np.r_[0.0, np.cumsum(rng.uniform(10, 40, 4))]
    z = np.cumsum(rng.uniform(-15, 15, len(w)))
    x0 = np.array([w0, float(np.interp(w0, w, z)) + 20 + dz, vw, 0, 0, 0])
    c = Contour(VEH2, x0, np.array([w[-1] * 0.8, z[-1] + 20]), w, z, 20, 2, 1,
                margin_w_ft=1, margin_z_ft=2)
    agree(build_contour(c, Settings(horizon=6)), build_contour(c, Settings(horizon=6, fast=False)))


def reference_fit(w: np.ndarray, zi: np.ndarray, max_segments: int) -> float:
    """Exact terrain-fit optimum: every set of slope-change points, each an LP (scipy/HiGHS)."""
    n, dw = len(w), np.diff(w)
    best = np.inf
    for r in range(min(max_segments - 1, n - 2) + 1):
        for changes in itertools.combinations(range(1, n - 1), r):
            # variables z (n), alpha (n - 1): z[k+1] - z[k] = alpha[k] dw[k]; alpha constant
            # across every interior point that is not a change point
            eq = []
            for k in range(n - 1):
                row = np.zeros(2 * n - 1)
                row[[k + 1, k, n + k]] = 1, -1, -dw[k]
                eq.append(row)
            for k in sorted(set(range(1, n - 1)) - set(changes)):
                row = np.zeros(2 * n - 1)
                row[[n + k, n + k - 1]] = 1, -1
                eq.append(row)
            bounds = [(zi[0], zi[0])] + [(v, None) for v in zi[1:-1]] + [(zi[-1], zi[-1])]
            res = linprog(np.r_[np.ones(n), np.zeros(n - 1)], A_eq=np.array(eq),
                          b_eq=np.zeros(len(eq)), bounds=bounds + [(None, None)] * (n - 1),
                          method="highs")
            if res.status == 0:
                best = min(best, res.fun - zi.sum())
    return best


def uneven_profile(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """4-8 points, spacings 1 ft (40 %) or 1-200 ft, heights with 500 ft cliffs."""
    n = int(rng.integers(4, 9))
    dw = np.where(rng.random(n - 1) < 0.4, 1.0, rng.uniform(1, 200, n - 1))
    cliffs = np.where(rng.random(n) < 0.3, rng.choice([-500.0, 500.0], n), 0.0)
    return np.r_[0.0, np.cumsum(dw)], np.cumsum(rng.normal(0, 20, n) + cliffs), int(rng.integers(2, 5))


def test_terrain_fit_fast_build_matches_the_exact_reference_on_uneven_cliffs():
    rng = np.random.default_rng(1)
    for _ in range(120):
        w, z, segments = uneven_profile(rng)
        ref = reference_fit(w, z, segments)
        assert tent_objective(w, z, segments) >= ref - 1e-6      # the tent is a feasible fit
        for fast in (True, False):
            r = solve_model(build_terrain_fit(TerrainFit(w, z, segments), Settings(fast=fast)).model)
            assert r.status == SolveStatus.OPTIMAL
            assert r.objective == pytest.approx(ref, rel=1e-5, abs=1e-3), (w, z, segments, fast)


def test_tent_objective_is_the_raise_of_a_two_segment_fit():
    # a spike next to the start: the tent breaks at it and falls to the far end
    w, z = np.array([0.0, 1.0, 101.0, 201.0]), np.array([0.0, 100.0, 0.0, 0.0])
    # apex at w = 1 (100 ft), line down to (201, 0): raises 50 at w = 101
    assert tent_objective(w, z, 2) == pytest.approx(50.0)
    assert tent_objective(w, z, 1) == 0.0                     # the straight line cannot clear it


def test_solver_warnings_never_reach_the_terminal(capfd):
    # these starts beyond the limits make SCIP print "EMAISM: numerical violation after
    # disaggregating variable" on its C streams (seen before the solves were silenced)
    rng = np.random.default_rng(0)
    for i in range(8):
        sp, hd = rng.uniform(42, 60), rng.uniform(0, 2 * np.pi)
        vz = rng.choice([-1, 1]) * rng.uniform(3.5, 6)
        x0 = start(10, (sp * np.cos(hd), sp * np.sin(hd)))
        x0[5], x0[6:8] = vz, rng.uniform(-2, 2, 2)
        goal = np.array([*rng.uniform(-60, 60, 2), 10 + rng.uniform(-10, 10)])
        if i % 2:
            x0[3:5] *= DISTINCT.max_speed_h_fps / VEH.max_speed_h_fps
        p = SingleGoal(DISTINCT if i % 2 else VEH, x0, goal)
        assert solve_single_goal(p, Settings(horizon=5), SolverOptions()).ok
        assert solve(build_single_goal(p, Settings(horizon=5, fast=False)), absolute_gap=1e-2).ok
    out, err = capfd.readouterr()
    assert "EMAISM" not in out + err and out + err == ""
