"""The lower bound of a leg's flight time: hand-derived cases and properties."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ctgplan.planner.lower_bound import Kinematics, contour_time_s, leg_bound, min_time_s, shortest_path_ft

K = Kinematics(speed_h_fps=100.0, accel_h_fps2=5.0, climb_fps=10.0, descent_fps=10.0,
               accel_z_fps2=5.0)


def test_min_time_rest_to_rest_by_hand():
    # 2000 ft at 100 ft/s, 5 ft/s^2: 1000 ft to speed up and to brake each -> 20 s + 20 s
    assert min_time_s(2000, 100, 5, True, True) == pytest.approx(40.0)
    # 500 ft never reaches 100 ft/s: 250 ft up and 250 ft down, 10 s each
    assert min_time_s(500, 100, 5, True, True) == pytest.approx(20.0)
    # from rest to a transition point: only the speed-up, sqrt(2 d / a)
    assert min_time_s(500, 100, 5, True, False) == pytest.approx(np.sqrt(200.0))
    assert min_time_s(3000, 100, 5, False, False) == pytest.approx(30.0)


def test_shortest_path_around_a_square_by_hand():
    square = shapely.box(-1, -1, 1, 1)
    d = shortest_path_ft(np.array([-10.0, 0]), np.array([10.0, 0]), [square])
    assert d == pytest.approx(2 * np.hypot(9, 1) + 2)
    # an obstacle off the straight way changes nothing
    far = shapely.box(50, 50, 60, 60)
    assert shortest_path_ft(np.array([-10.0, 0]), np.array([10.0, 0]), [far]) == pytest.approx(20)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-400, 400), st.floats(-400, 400), st.floats(20, 150)),
                min_size=1, max_size=5))
def test_shortest_path_is_between_the_line_and_any_free_detour(boxes):
    obstacles = [shapely.box(x - r, y - r, x + r, y + r) for x, y, r in boxes]
    a, b = np.array([-1000.0, 0]), np.array([1000.0, 0])
    d = shortest_path_ft(a, b, obstacles)
    assert d >= 2000 - 1e-6
    # over the top of everything: a free polyline, so never shorter than the shortest path
    top = max(y + r for _, y, r in boxes) + 1
    detour = np.array([a, [a[0], top], [b[0], top], b])
    if not shapely.intersects(shapely.LineString(detour), shapely.union_all(obstacles)):
        assert d <= np.linalg.norm(np.diff(detour, axis=0), axis=1).sum() + 1e-6


def test_contour_band_forces_the_climb():
    s = np.arange(0, 1001, 50.0)
    flat = contour_time_s(s, np.zeros_like(s), 150, 15, 25, K)
    assert flat == pytest.approx(1000 / 100)
    # a 200 ft cliff between the samples at 450 and 500 ft: at 450 the band is 135-175 ft,
    # at 500 it is 335-375 ft, so 160 ft of climb at 10 ft/s between them: 4.5 + 16 + 5 s
    cliff = np.where(s >= 500, 200.0, 0.0)
    assert contour_time_s(s, cliff, 150, 15, 25, K) == pytest.approx(25.5)


def test_leg_bound_is_the_slower_of_horizontal_and_vertical_plus_take_off():
    b = leg_bound(np.array([0.0, 0, 100]), np.array([2000.0, 0, 600]), K, True, True,
                  takeoff_s=12.0)
    assert b.horizontal_s == pytest.approx(40.0)
    # 500 ft of climb at 10 ft/s with 5 ft/s^2: 50 s + 2 s
    assert b.vertical_s == pytest.approx(52.0)
    assert b.bound_s == pytest.approx(64.0)
