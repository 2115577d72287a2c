"""Flights with the onboard sensor: a city learned as it is flown (and what that cost against
the city known), the sensor set from the command line, and seeded misses that break the
braking rule's premise, which the monitor catches."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from ctgplan.cli.app import app
from ctgplan.missions.citygen import prism_distance_ft
from ctgplan.missions.model import Sensor
from ctgplan.planner.sensor import sensed_speed_fps
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import read_log

from .conftest import EXAMPLES, runner


def test_a_city_learned_as_it_is_flown(tmp_path, flown):
    """The city block with every building unknown and a 1,500 ft sensor: each building enters
    the planner's world when seen (logged, in the summary), the speed bound holds the braking
    rule on every step, and the truth's buildings are kept clear of."""
    mission = tmp_path / "m.yaml"
    mission.write_text((EXAMPLES / "city_block.yaml").read_text() + "sensor: {range_ft: 1500, known: [T3]}\n")
    r = runner.invoke(app, ["fly", str(mission), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["clearance_breaches"] == 0
    assert _least_building_ft(EXAMPLES / "city_block.yaml", _truth(tmp_path / "o")) >= 20.0 - 2.0
    sensor = s["sensor"]
    # what ignorance cost: against the example flown with every building known, as fly does
    known = flown("city_block.yaml").summary
    assert sensor["known"] == {"outcome": "completed", "mission_time_s": known["mission_time_s"]}
    assert sensor["time_lost_s"] == pytest.approx(s["mission_time_s"] - known["mission_time_s"])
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
    assert "time_lost_s" not in s                          # no reference for an unfinished flight
    # the log carries the sensor as flown: a report of it knows the sensor too
    from ctgplan.reports.analysis.run_data import run_view
    from ctgplan.reports.log.reader import read_log

    v = run_view(read_log(tmp_path / "o" / "run.mcap"))
    assert v.world.mission.sensor.range_ft == 500.0 and v.summary["sensor"]["range_ft"] == 500.0
    r = runner.invoke(app, ["fly", str(EXAMPLES / "u_trap.yaml"), "--out", str(tmp_path / "p"),
                            "--set", "sensor.fov_h_deg=90"])
    assert r.exit_code == 2 and "sensor.range_ft" in r.output and not (tmp_path / "p").exists()


def _least_building_ft(mission, x):
    """The least 3-D distance of the truth samples ``x`` to the mission's buildings (flat
    ground at 0 ft), computed here, not by the monitor."""
    from ctgplan.missions.loader import load_mission
    from ctgplan.terrain.world import World

    env = World.from_mission(load_mission(mission)).env
    prisms = [(env.footprints[k], float(env.tops_ft[k])) for k in range(len(env.buildings))]
    return float(prism_distance_ft(prisms, x[:, :3]).min())


def _truth(out):
    log = read_log(out / "run.mcap")
    return np.concatenate([rows(m) for m in log.messages("/ctgplan/state")])


@pytest.mark.parametrize("misses", [0.0, 0.8])
def test_missed_sightings_break_the_braking_rule_and_the_monitor_says_so(tmp_path, misses):
    """The braking rule counts on a building being seen once it is within the range. Looks
    that miss (seeded: seed 4, each look missing with probability 0.8) see the U's base 4 s
    late, from inside the pocket, too near to stop: the monitor reports the strike (exit 7,
    the incursions named in summary.json), and the truth samples inside the base's prism say
    the same. Without misses the same flight keeps its clearance."""
    out = tmp_path / "o"
    r = runner.invoke(app, ["fly", str(EXAMPLES / "u_trap.yaml"), "--out", str(out), "--seed", "4",
                            "--set", "sensor.range_ft=800", "--set", f"sensor.miss_probability={misses}",
                            "--no-known-reference"])
    s = json.loads((out / "summary.json").read_text())
    x = _truth(out)
    base = shapely.box(1160.0, -350.0, 1240.0, 350.0)          # BASE: north 1160-1240, 700 ft wide
    inside = prism_distance_ft([(base, 400.0)], x[:, :3]) <= 1e-9
    if misses == 0.0:       # every building kept clear in 3-D, from the truth samples
        assert r.exit_code == 0, r.output
        assert s["incursions"] == 0 and not inside.any() and s["sensor"]["first_seen_s"]["BASE"] == 12.0
        assert _least_building_ft(EXAMPLES / "u_trap.yaml", x) >= 20.0 - 2.0
        return
    assert r.exit_code == 7, r.output
    assert s["sensor"]["first_seen_s"]["BASE"] > 12.0                  # seen late
    assert s["incursions"] > 0 and {i["obstacle"] for i in s["incursion_list"]} == {"BASE"}
    assert inside.any()                                                # the truth agrees
    assert "DEGRADED" in r.output.strip().splitlines()[-1]


def test_a_short_sighted_vehicle_slows_round_what_it_cannot_see_and_completes(tmp_path, flown):
    """A 300 ft sensor over the city block: the speed bound holds stopping inside what is seen
    of the way (never more than the range allows, often less, round the corners of the
    blocks it turns by), the plans turn round the blocks as they appear instead of waiting
    beside them, and the mission completes with no incursion, slower than fully known."""
    out = tmp_path / "o"
    r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(out),
                            "--set", "sensor.range_ft=300", "--no-known-reference"])
    assert r.exit_code in (0, 7), r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "completed" and s["incursions"] == 0
    assert s["mission_time_s"] > flown("city_block.yaml").summary["mission_time_s"]
    from ctgplan.reports.log import topics as lt

    steps = read_log(out / "run.mcap").messages(lt.STEP)
    cap = sensed_speed_fps(Sensor(range_ft=300.0), 6.0, 1.0, 20.0)
    bounds = np.array([m["speed_bound_fps"] for m in steps if m.get("speed_bound_fps") is not None])
    assert bounds.max() <= cap + 1e-6 and (bounds < 0.9 * cap).sum() >= 5
