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
