"""The vehicle model: exact discretization, named states, the renegade set."""

from __future__ import annotations

import numpy as np
import pytest

from ctgplan.missions.params import MilpParams, Params, VehicleParams
from ctgplan.planner.vehicle import AN, VN, N, VehicleModel, continuous, discretize


def test_exact_discretization_of_the_lagged_triple_integrator():
    # one axis, tau = 1 s, dt = 1 s, from rest with u = 1: a(t) = 1 - e^-t,
    # v(t) = t - 1 + e^-t, p(t) = t^2 / 2 - t + 1 - e^-t   (hand-integrated)
    a, b = discretize(*continuous(1.0, 1.0), 1.0)
    x = np.zeros(9)
    u = np.array([1.0, 0.0, 0.0])
    x1 = a @ x + b @ u
    e = np.exp(-1.0)
    assert x1[AN] == pytest.approx(1 - e)
    assert x1[VN] == pytest.approx(e)
    assert x1[N] == pytest.approx(0.5 - 1 + 1 - e)


def test_renegade_is_the_thesis_values_in_feet():
    v = Params().vehicle
    assert v.vlim_fps == pytest.approx(5 / 0.3048)
    assert v.max_speed_h_fps == pytest.approx(40 / 0.3048)
    assert v.max_accel_h_hover_fps2 == pytest.approx(2 / 0.3048)
    assert (v.tau_h_s, v.tau_z_s) == (1.0, 1.0)
    assert (Params().milp.horizon_steps, Params().milp.polygon_sides) == (15, 16)
    assert (Params().takeoff.normal_climb_fps, Params().takeoff.normal_height_ft) == (2.0, 100.0)
    assert Params().landing.approach_height_ft == 200.0


def test_modes_coincide_only_when_pair_and_limits_match():
    same = VehicleModel.from_params(VehicleParams(), MilpParams())
    assert same.modes_coincide
    slow_hover = VehicleModel.from_params(VehicleParams(max_accel_h_hover_fps2=3.0), MilpParams())
    assert not slow_hover.modes_coincide


def test_speed_table_interpolates():
    m = VehicleModel.from_params(VehicleParams(), MilpParams())
    assert m.speed_limit_fps(0) == 10.0 and m.speed_limit_fps(100) == pytest.approx(32.5)
    assert m.speed_limit_fps(1e5) == 131.0


def test_a_disturbance_moves_the_velocity_by_d_dt_and_the_position_by_half_d_dt2():
    # v' = a + d with d constant and the lag of a untouched: over dt = 1 s from rest with no
    # command, v = d and p = d / 2 (hand-integrated); the acceleration stays 0
    m = VehicleModel.from_params(VehicleParams(), MilpParams())
    w = m.with_disturbance(np.array([2.0, -1.0]))
    x1 = w.step(np.zeros(9), np.zeros(3), True)
    np.testing.assert_allclose(x1[:6], [1.0, -0.5, 0.0, 2.0, -1.0, 0.0])
    np.testing.assert_allclose(x1[6:], 0.0)
    assert w.push_fps2 == pytest.approx(np.sqrt(5.0))
    # braking counts the push against it, never below a quarter of itself
    assert w.braking_fps2(6.0) == pytest.approx(6.0 - np.sqrt(5.0))
    assert w.braking_fps2(2.0) == pytest.approx(0.5)
    # moving along a heading: a tailwind takes from the braking, a headwind adds to it, a
    # crosswind takes its share of the circle (push 2 ft/s^2 north, braking 6 ft/s^2)
    n = m.with_disturbance(np.array([2.0, 0.0]))
    assert n.braking_fps2(6.0, np.array([1.0, 0.0])) == pytest.approx(4.0)
    assert n.braking_fps2(6.0, np.array([-1.0, 0.0])) == pytest.approx(8.0)
    assert n.braking_fps2(6.0, np.array([0.0, 1.0])) == pytest.approx(np.sqrt(32.0))
    # nothing (or rounding) is the model itself
    calm = m.with_disturbance(np.array([1e-12, 0.0]))
    assert calm.drift is None and calm.push_fps2 == 0.0 and calm.braking_fps2(6.0) == 6.0


def test_in_wind_the_ground_speed_is_capped_so_that_the_airspeed_holds_on_any_heading():
    p = Params()
    v = VehicleModel.from_params(p.vehicle, p.milp)
    vmax = p.vehicle.max_speed_h_fps
    assert v.ground_speed_cap_fps(0.1) == vmax                     # calm: the limit
    pushed = v.with_disturbance(np.array([1.2, -1.6]))            # |push| 2 ft/s^2
    assert pushed.ground_speed_cap_fps(0.1) == pytest.approx(vmax - 20.0)   # a 20 ft/s wind
    assert pushed.ground_speed_cap_fps(0.0) == vmax                # no drag: no wind to infer
    assert pushed.ground_speed_cap_fps(0.01) == v.vlim_fps         # 200 ft/s of wind: the floor
    # along a heading: the wind (12, -16) ft/s; straight into it the limit less 20 ft/s,
    # with it the limit (not more), across it sqrt(limit^2 - 20^2)
    into = -np.array([0.6, -0.8])
    assert pushed.ground_speed_cap_fps(0.1, into) == pytest.approx(vmax - 20.0)
    assert pushed.ground_speed_cap_fps(0.1, -into) == pytest.approx(vmax)
    across = np.array([0.8, 0.6])
    s = pushed.ground_speed_cap_fps(0.1, across)
    assert s == pytest.approx(np.sqrt(vmax ** 2 - 400.0))
    assert np.hypot(*(s * across - np.array([12.0, -16.0]))) == pytest.approx(vmax)


def test_the_gusts_the_wind_estimate_missed_come_off_the_airspeed():
    # the wind may be 5 ft/s off the estimate's (12, -16) ft/s: the airspeed is held at the
    # limit less 5, which keeps it within the limit for any wind within 5 ft/s of it
    p = Params()
    v = VehicleModel.from_params(p.vehicle, p.milp)
    vmax = p.vehicle.max_speed_h_fps
    pushed = v.with_disturbance(np.array([1.2, -1.6]), wind_error_fps=5.0)
    assert pushed.wind_error_fps == 5.0
    into = -np.array([0.6, -0.8])
    assert pushed.ground_speed_cap_fps(0.1, into) == pytest.approx(vmax - 5.0 - 20.0)
    assert pushed.ground_speed_cap_fps(0.1) == pytest.approx(vmax - 5.0 - 20.0)
    across = np.array([0.8, 0.6])
    s = pushed.ground_speed_cap_fps(0.1, across)
    assert s == pytest.approx(np.sqrt((vmax - 5.0) ** 2 - 400.0))
    rng = np.random.default_rng(0)
    for _ in range(200):              # any wind within 5 ft/s: the airspeed within the limit
        off = rng.normal(size=2)
        w = np.array([12.0, -16.0]) + 5.0 * rng.random() * off / np.linalg.norm(off)
        assert np.hypot(*(s * across - w)) <= vmax + 1e-9
    # a tailwind does not raise the ground speed above the limit, margin or not
    assert pushed.ground_speed_cap_fps(0.1, -into) == pytest.approx(vmax)
    # calm air: no wind to be off from, the limit
    assert v.with_disturbance(np.zeros(2), wind_error_fps=5.0).ground_speed_cap_fps(0.1) == vmax
