"""The lower bound of a leg's flight time: hand-derived cases and properties."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ctgplan.planner.lower_bound import (
    Kinematics,
    contour_time_s,
    from_entry,
    leg_bound,
    min_time_from_s,
    min_time_s,
    shortest_path_ft,
)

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


def test_min_time_from_a_known_speed_by_hand():
    # 30 ft/s, 5 ft/s^2, to rest over 1000 ft: peak^2 = (900 + 10000) / 2 = 5450 ft^2/s^2
    vp = np.sqrt(5450.0)
    assert min_time_from_s(1000, 100, 5, 30, True) == pytest.approx((2 * vp - 30) / 5)
    # at the speed limit already, to rest over 2000 ft: 1000 ft at 100 ft/s, then 20 s braking
    assert min_time_from_s(2000, 100, 5, 100, True) == pytest.approx(30.0)
    # too fast to stop in 10 ft: at least the time to stop
    assert min_time_from_s(10, 100, 5, 50, True) == pytest.approx(10.0)
    # to a transition: 20 -> 100 ft/s takes 16 s and 960 ft, then 40 ft at 100 ft/s
    assert min_time_from_s(1000, 100, 5, 20, False) == pytest.approx(16.4)
    assert min_time_from_s(100, 100, 5, 0, False) == pytest.approx(np.sqrt(40.0))


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 5000), st.floats(0, 120), st.booleans())
def test_min_time_from_a_speed_lies_between_the_free_start_and_rest(d, v0, end_rest):
    t = min_time_from_s(d, 100, 5, v0, end_rest)
    assert min_time_s(d, 100, 5, False, end_rest) <= t + 1e-9
    if not end_rest:                    # a flying start never hurts a transition
        assert t <= min_time_s(d, 100, 5, True, end_rest) + 1e-9
    assert min_time_from_s(d, 100, 5, 0.0, end_rest) == pytest.approx(
        min_time_s(d, 100, 5, True, end_rest), abs=1e-9)


def test_a_leg_from_a_slow_entry_is_bounded_from_it_and_never_below_any_start():
    a, b = np.array([0.0, 0, 100]), np.array([2000.0, 0, 100])
    free = leg_bound(a, b, K, False, True)               # a transition's flying start: 30 s
    assert free.bound_s == pytest.approx(30.0)
    # began 10 ft past the waypoint at 10 ft/s (and 2 ft/s downwards)
    slow = from_entry(free, a, np.array([10.0, 0, 100]), np.array([10.0, 0, -2]), b, K, True, 0.0)
    assert slow.bound_s == pytest.approx(min_time_from_s(1990, 100, 5, 10, True))
    assert slow.bound_s > free.bound_s and slow.free_entry_s == pytest.approx(30.0)
    assert slow.entry_speed_fps == pytest.approx(10.0)
    # at full speed in the way's direction the free bound holds (the flight's own is lower)
    fast = from_entry(free, a, np.array([0.0, 0, 100]), np.array([100.0, 0, 0]), b, K, True, 0.0)
    # around an obstacle: the way from the entry is the start's less the distance moved
    wall = [shapely.box(900, -50, 1100, 50)]
    around = leg_bound(a, b, K, False, True, obstacles=wall)
    moved = from_entry(around, a, np.array([10.0, 0, 100]), np.zeros(3), b, K, True, 0.0)
    assert moved.path_ft == pytest.approx(around.path_ft - 10.0)
    assert moved.path_ft <= shortest_path_ft(np.array([10.0, 0]), b[:2], wall) + 1e-9
    assert fast.bound_s == pytest.approx(30.0) and fast.free_entry_s == pytest.approx(30.0)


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


def _longest_path_s(s, ground, height, minus, plus, k):
    """The bound without the horizontal acceleration: the longest path over the samples."""
    lo, hi = ground + height - minus, ground + height + plus
    t = np.zeros(len(s))
    for j in range(1, len(s)):
        up = np.maximum(lo[j] - hi[:j], 0) / k.climb_fps
        down = np.maximum(lo[:j] - hi[j], 0) / k.descent_fps
        t[j] = np.max(t[:j] + np.maximum(np.maximum(up, down), (s[j] - s[:j]) / k.speed_h_fps))
    return t[-1]


def test_contour_bound_on_flat_ground_is_the_straight_flight():
    s = np.arange(0, 1001, 50.0)
    flat = np.zeros_like(s)
    assert contour_time_s(s, flat, 150, 15, 25, K) == pytest.approx(1000 / 100)
    # rest to rest: 2 sqrt(d / a); the speed between samples is relaxed, so a little under
    rest = contour_time_s(s, flat, 150, 15, 25, K, True, True)
    assert 0.99 * 2 * np.sqrt(1000 / 5) <= rest <= 2 * np.sqrt(1000 / 5) + 1e-6


def test_contour_band_forces_the_climb_and_the_braking_before_it():
    s = np.arange(0, 1001, 50.0)
    # a 200 ft cliff between the samples at 450 and 500 ft: at 450 the band is 135-175 ft,
    # at 500 it is 335-375 ft, so 160 ft of climb at 10 ft/s between them: 16 s there.
    # Without the horizontal acceleration: 4.5 + 16 + 5 s. With it the vehicle must
    # also be slow at the cliff (at most sqrt(2 (50/16)^2 + 2 a 50) ~ 23 ft/s at its
    # edge), which a flight that brakes to a stop there bounds from above: from 67 ft/s
    # over 450 ft (13.4 s), 16 s, from rest over 500 ft (14.1 s).
    cliff = np.where(s >= 500, 200.0, 0.0)
    assert _longest_path_s(s, cliff, 150, 15, 25, K) == pytest.approx(25.5)
    t = contour_time_s(s, cliff, 150, 15, 25, K)
    assert 25.5 + 5.0 < t <= np.sqrt(2 * 450 / 5) + 16 + np.sqrt(2 * 500 / 5) + 1e-6
    rest = contour_time_s(s, cliff, 150, 15, 25, K, True, True)
    assert t < rest <= 2 * np.sqrt(450 / 5) + 16 + 2 * np.sqrt(500 / 5) + 1e-6


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-60, 60), min_size=3, max_size=30), st.booleans(), st.booleans())
def test_contour_bound_lies_between_the_relaxation_and_a_flight_that_follows_the_band(
        steps, start_rest, end_rest):
    s = np.arange(len(steps) + 1) * 50.0
    ground = np.concatenate([[0.0], np.cumsum(steps)])
    t = contour_time_s(s, ground, 150, 15, 25, K, start_rest, end_rest)
    assert t >= _longest_path_s(s, ground, 150, 15, 25, K) - 1e-6
    # a flight at one speed that follows the ground at the commanded height, speeding
    # up from and braking to rest at the vertical limits' pace: always feasible
    slope = np.abs(np.diff(ground)) / np.diff(s)
    v = min(K.speed_h_fps, float(np.min(K.climb_fps / np.maximum(slope, 1e-9))))
    length, n = s[-1], int(start_rest) + int(end_rest)
    if length >= n * v * v / (2 * K.accel_h_fps2):
        assert t <= length / v + n * v / (2 * K.accel_h_fps2) + 1e-6


def test_leg_bound_is_the_slower_of_horizontal_and_vertical_plus_take_off():
    b = leg_bound(np.array([0.0, 0, 100]), np.array([2000.0, 0, 600]), K, True, True,
                  takeoff_s=12.0)
    assert b.horizontal_s == pytest.approx(40.0)
    # 500 ft of climb at 10 ft/s with 5 ft/s^2: 50 s + 2 s
    assert b.vertical_s == pytest.approx(52.0)
    assert b.bound_s == pytest.approx(64.0)


def test_a_first_leg_is_bounded_below_the_maps_layers_not_the_take_off_height():
    # Helsinki: the take-off climbs to 100 ft, above the 60 ft blocks, but the leg's map
    # ends 30 ft above the start and KLUUVI (70 ft AGL): the bound's way goes between the
    # blocks (1,336 ft; over the roofs it would be the straight 1,240 ft)
    from ctgplan.missions.loader import load_mission
    from ctgplan.planner.lower_bound import mission_leg_bound
    from ctgplan.terrain.world import World

    from ..conftest import EXAMPLES

    w = World.from_mission(load_mission(EXAMPLES / "helsinki.yaml"))
    straight = float(np.hypot(100 - -950, 840 - 180))
    b = mission_leg_bound(w, 0)
    assert b.path_ft == pytest.approx(1336.3, abs=1.0)
    assert b.path_ft > straight + 90
