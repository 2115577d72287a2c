"""The contour legs' speed bound: the vertical times it is built from, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from ctgplan.missions.params import MilpParams, VehicleParams
from ctgplan.planner.contour_speed import CLIMB_RESERVE, _band_times_s, vertical_change_s
from ctgplan.planner.vehicle import VehicleModel


def test_vertical_change_by_hand():
    v, a = 10.0, 5.0
    # from rest: 2 s and 10 ft to reach 10 ft/s, then 90 ft at 10 ft/s
    assert vertical_change_s(np.array([100.0]), np.array([0.0]), v, a)[0] == pytest.approx(11.0)
    # already at the limit toward the need: the way at the limit
    assert vertical_change_s(np.array([100.0]), np.array([10.0]), v, a)[0] == pytest.approx(10.0)
    # moving away at 10 ft/s: 2 s to stop, 10 ft further away, then 110 ft from rest
    assert vertical_change_s(np.array([100.0]), np.array([-10.0]), v, a)[0] == pytest.approx(14.0)
    # too short to reach the limit: d = a t^2 / 2
    assert vertical_change_s(np.array([2.5]), np.array([0.0]), v, a)[0] == pytest.approx(1.0)


def _vehicle(vz_fps=10.0, az_fps2=5.0):
    p = VehicleParams(min_speed_z_fps=-vz_fps, max_speed_z_fps=vz_fps,
                      min_accel_z_fps2=-az_fps2, max_accel_z_fps2=az_fps2)
    return VehicleModel.from_params(p, MilpParams())


def test_band_times_through_a_valley_turn_the_vertical_speed_round():
    veh = _vehicle()
    r = CLIMB_RESERVE * 10.0
    # the vehicle at 100 ft, level; band 1 (0-60 ft) is 40 ft below it, band 2
    # (200-260 ft) 140 ft above band 1's top
    lo, hi = np.array([0.0, 200.0]), np.array([60.0, 260.0])
    t = _band_times_s(lo, hi, 100.0, 0.0, veh)
    first = vertical_change_s(np.array([40.0]), np.array([0.0]), r, 5.0)[0]
    assert t[0] == pytest.approx(first)
    # band 2 from band 1: 140 ft at the reserve rate, plus the turn from descent to climb
    assert t[1] == pytest.approx(first + 140.0 / r + r / 5.0)
    # inside the first band already: no time needed for it, and band 2 straight from now
    t = _band_times_s(np.array([80.0, 200.0]), np.array([120.0, 260.0]), 100.0, 0.0, veh)
    assert t[0] == 0.0
    assert t[1] == pytest.approx(vertical_change_s(np.array([100.0]), np.array([0.0]), r, 5.0)[0])


def test_latest_speed_brakes_to_meet_the_time_by_hand():
    from ctgplan.planner.contour_speed import latest_speed_fps

    s, t = np.array([100.0, 100.0]), np.array([5.0, 10.0])
    got = latest_speed_fps(s, t, 3.0)
    # from 27.5 ft/s braking at 3 ft/s^2: 27.5 t - 1.5 t^2 = 100 at t = 5 s
    assert got[0] == pytest.approx(27.5)
    # 10 s is more than the 8.2 s a stop from sqrt(2 a s) takes: stop short, wait
    assert got[1] == pytest.approx(np.sqrt(600.0))
    # no braking: the speed held all the way
    np.testing.assert_allclose(latest_speed_fps(s, t, 0.0), [20.0, 10.0])
