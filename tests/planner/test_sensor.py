"""The onboard sensor: what one look sees (range, fields of view, occlusion), when a sighting
reaches the planner, how far it sees along a way, and the braking rule (the flights:
tests/fly/test_sensor_flights.py)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from ctgplan.missions.model import Sensor
from ctgplan.planner.sensor import Body, Occluders, Sensing, in_sight, seen_way_ft, sensed_speed_fps


def box(name: str, n0: float, n1: float, e0: float, e1: float, top_ft: float) -> Body:
    return Body(name, shapely.box(n0, e0, n1, e1), top_ft)


# a wide block 200-300 ft north, a narrower one behind it at 500-600 ft, one to the south
FRONT = box("FRONT", 200, 300, -50, 50, 100.0)
BEHIND = box("BEHIND", 500, 600, -30, 30, 100.0)
SOUTH = box("SOUTH", -300, -200, -50, 50, 100.0)
ALL = [FRONT, BEHIND, SOUTH]


def test_a_building_behind_another_is_not_seen_until_it_is_in_sight():
    s = Sensor(range_ft=1000.0)
    at = np.array([0.0, 0.0, 50.0])
    assert sorted(in_sight(s, at, None, ALL, ALL)) == ["FRONT", "SOUTH"]
    # stepped 200 ft east the line to BEHIND's west wall passes beside FRONT
    assert "BEHIND" in in_sight(s, np.array([0.0, 200.0, 50.0]), None, ALL, ALL)
    # above FRONT's roof the line passes over it
    assert "BEHIND" in in_sight(s, np.array([0.0, 0.0, 150.0]), None, ALL, ALL)
    # no occlusion: everything in range
    assert sorted(in_sight(Sensor(range_ft=1000.0, occlusion=False), at, None, ALL, ALL)) == \
        ["BEHIND", "FRONT", "SOUTH"]


def test_range_and_fields_of_view():
    at = np.array([0.0, 0.0, 50.0])
    assert in_sight(Sensor(range_ft=150.0), at, None, ALL, ALL) == []           # FRONT is 200 ft off
    north = np.array([1.0, 0.0])
    assert in_sight(Sensor(range_ft=1000.0, fov_h_deg=90.0), at, north, ALL, ALL) == ["FRONT"]
    # a narrow vertical field of view from high above: the walls are far below the horizon
    high = np.array([0.0, 0.0, 2000.0])
    assert in_sight(Sensor(range_ft=5000.0, fov_v_deg=10.0), high, None, ALL, ALL) == []


def test_the_terrain_hides_what_lies_behind_a_ridge():
    s = Sensor(range_ft=1000.0)
    ridge = lambda north, east: np.where((north > 100) & (north < 150), 400.0, 0.0)   # noqa: E731
    at = np.array([0.0, 0.0, 50.0])
    assert in_sight(s, at, None, ALL, ALL, ridge) == ["SOUTH"]


def test_a_sighting_reaches_the_planner_after_its_delay_and_misses_are_seeded():
    s = Sensor(range_ft=1000.0, delay_s=2.0, update_s=1.0)
    sensing = Sensing.start(s, ["FRONT", "BEHIND", "SOUTH"], seed=0)
    at = np.array([0.0, 0.0, 50.0])
    assert sensing.look(0.0, at, None, ALL, None) == []
    assert sensing.look(1.0, at, None, ALL, None) == []
    assert sensing.look(2.0, at, None, ALL, None) == ["FRONT", "SOUTH"]
    assert sensing.first_seen_s == {"FRONT": 0.0, "SOUTH": 0.0} and sensing.unseen == {"BEHIND"}

    def seen_at(seed: int) -> dict[str, float]:
        miss = Sensing.start(Sensor(range_ft=1000.0, miss_probability=0.7), ["FRONT"], seed)
        for k in range(40):
            miss.look(float(k), at, None, ALL, None)
        return miss.first_seen_s

    assert seen_at(3) == seen_at(3) and seen_at(3)["FRONT"] > 0.0       # missed, then seen
    # known buildings are never looked for
    assert Sensing.start(Sensor(range_ft=1.0, known=("FRONT",)), ["FRONT", "SOUTH"], 0).unseen == {"SOUTH"}


def test_the_braking_rule_stops_inside_the_sensed_range():
    s = Sensor(range_ft=600.0, update_s=1.0, delay_s=0.5)
    v = sensed_speed_fps(s, brake_fps2=6.0, lag_s=1.0, clearance_ft=20.0)
    # v (lag + look period + delay + the step the plan starts after) + v^2 / (2 a) = range - clearance
    assert v * (1.0 + 1.0 + 0.5 + 1.0) + v * v / 12.0 == pytest.approx(580.0)
    assert sensed_speed_fps(Sensor(range_ft=10.0), 6.0, 1.0, 20.0) == 0.0
    # what is seen of the way ahead, not the range, when that is less
    w = sensed_speed_fps(s, 6.0, 1.0, 20.0, seen_ft=220.0, step_s=0.5)
    assert w * (1.0 + 1.0 + 0.5 + 0.5) + w * w / 12.0 == pytest.approx(200.0)


# a corner block: north 100-250 ft, east 20-200 ft, 100 ft tall; a way north 300 ft, then east
CORNER = box("CORNER", 100, 250, 20, 200, 100.0)
WAY = np.array([[0.0, 0.0, 50.0], [300.0, 0.0, 50.0], [300.0, 300.0, 50.0]])


def test_a_way_round_a_corner_is_seen_up_to_the_corner():
    s, occ = Sensor(range_ft=1000.0), Occluders.of([CORNER])
    # from the start the street north is open; past the corner the block hides the way: the
    # line to (300, e) grazes the block's corner (250, 20.5) at e = 24.6 ft, so the sample at
    # 325 ft of way (e = 25) is hidden and 300 ft is what is seen
    assert seen_way_ft(s, WAY[0], None, WAY, occ) == 300.0
    # over the roof all of it is in sight (the way ends inside the range: the range)
    high = WAY + [0.0, 0.0, 100.0]
    assert seen_way_ft(s, high[0], None, high, occ) == 1000.0
    # the range and the field of view cut it too: 200 ft of range; a way behind a 90 deg view
    assert seen_way_ft(Sensor(range_ft=200.0), WAY[0], None, WAY, occ) == 200.0
    back = WAY * [-1.0, 1.0, 1.0]
    assert seen_way_ft(Sensor(range_ft=1000.0, fov_h_deg=90.0), back[0], np.array([1.0, 0.0]),
                       back, Occluders.of([])) == 0.0
