"""The onboard sensor: what one look sees (range, fields of view, occlusion), when a sighting
reaches the planner, the braking rule, and a flight that learns its city as it goes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from ctgplan.cli.app import app
from ctgplan.missions.model import Sensor
from ctgplan.planner.sensor import Body, Sensing, in_sight, sensed_speed_fps

from ..fly.conftest import EXAMPLES, runner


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
    # v (lag + look period + delay) + v^2 / (2 a) = range - clearance
    assert v * (1.0 + 1.0 + 0.5) + v * v / 12.0 == pytest.approx(580.0)
    assert sensed_speed_fps(Sensor(range_ft=10.0), 6.0, 1.0, 20.0) == 0.0


def test_a_city_learned_as_it_is_flown(tmp_path):
    """The city block with every building unknown and a 1,500 ft sensor: each building enters
    the planner's world when seen (logged, in the summary), the speed bound holds the braking
    rule on every step, and the truth's buildings are kept clear of."""
    mission = tmp_path / "m.yaml"
    mission.write_text((EXAMPLES / "city_block.yaml").read_text() + "sensor: {range_ft: 1500, known: [T3]}\n")
    r = runner.invoke(app, ["fly", str(mission), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["clearance_breaches"] == 0
    sensor = s["sensor"]
    assert "T3" not in sensor["first_seen_s"] and sensor["seen"] >= 2 and sensor["replans"] >= 1
    from ctgplan.reports.log import topics as lt
    from ctgplan.reports.log.reader import read_log

    log = read_log(tmp_path / "o" / "run.mcap")
    sightings = [m for m in log.messages(lt.EVENT) if m.get("seen")]
    assert {n for m in sightings for n in m["seen"]} == set(sensor["first_seen_s"])
    cap = sensed_speed_fps(Sensor(range_ft=1500.0), 6.0, 1.0, 20.0)
    bounds = [m["speed_bound_fps"] for m in log.messages(lt.STEP) if m.get("speed_bound_fps") is not None]
    assert bounds and max(bounds) <= cap + 1e-6 and max(bounds) > 0.9 * cap
    # the Foxglove scene draws what is still unseen apart: labelled so until its sighting
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    labels = []
    with open(tmp_path / "o" / "run.mcap", "rb") as fh:
        for _s, _ch, m in make_reader(fh).iter_messages(topics=["/scene"]):
            labels.append({t.text for e in SceneUpdate.FromString(m.data).entities for t in e.texts})
    unseen_first = {t.removesuffix(" (unseen)") for t in labels[0] if t.endswith(" (unseen)")}
    assert unseen_first == {"T1", "T2", "L1", "L2"} >= set(sensor["first_seen_s"])     # T3 is known
    assert "T3" in labels[0] and not any(t.endswith(" (unseen)") and t.removesuffix(" (unseen)")
                                         in sensor["first_seen_s"] for t in labels[-1])
    # the report rebuilds each map on the world the planner had then
    from ctgplan.reports.analysis.run_data import run_view
    from ctgplan.reports.analysis.timeline import first_seen, known_at

    v = run_view(log)
    assert first_seen(v) == sensor["first_seen_s"]
    for t in sorted(set(sensor["first_seen_s"].values())) + [-1.0]:
        had = {n for n, at in sensor["first_seen_s"].items() if at <= t} | {"T3"}
        assert {b.name for b in known_at(v, v.world, t).mission.buildings} == had
    # validate names the unknown building in known:
    bad = tmp_path / "bad.yaml"
    bad.write_text((EXAMPLES / "city_block.yaml").read_text() + "sensor: {range_ft: 500, known: [NOPE]}\n")
    r = runner.invoke(app, ["validate", str(bad)])
    assert r.exit_code == 2 and "sensor.known[0]" in r.output and "no building of this name" in r.output


def test_a_sensor_is_set_from_the_command_line_and_checked(tmp_path):
    r = runner.invoke(app, ["fly", str(EXAMPLES / "u_trap.yaml"), "--out", str(tmp_path / "o"),
                            "--max-sim-s", "3", "--set", "sensor.range_ft=500", "--set", "sensor.fov_h_deg=120"])
    assert r.exit_code == 5, r.output                      # timed out, as asked
    s = json.loads((tmp_path / "o" / "summary.json").read_text())["sensor"]
    assert s["range_ft"] == 500.0 and s["sensor"]["fov_h_deg"] == 120.0
    # the log carries the sensor as flown: a report of it knows the sensor too
    from ctgplan.reports.analysis.run_data import run_view
    from ctgplan.reports.log.reader import read_log

    v = run_view(read_log(tmp_path / "o" / "run.mcap"))
    assert v.world.mission.sensor.range_ft == 500.0 and v.summary["sensor"]["range_ft"] == 500.0
    r = runner.invoke(app, ["fly", str(EXAMPLES / "u_trap.yaml"), "--out", str(tmp_path / "p"),
                            "--set", "sensor.fov_h_deg=90"])
    assert r.exit_code == 2 and "sensor.range_ft" in r.output and not (tmp_path / "p").exists()
