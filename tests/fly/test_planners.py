"""The alternatives the thesis rejects, flown on the same closed loop.

What the tests fix is what the issue asks to be true whatever the numbers: the
obstacle MILP with a horizon shorter than the way around the U is ended as
``trapped`` (not left to its time limit), the CTG planner completes the same
mission, the visibility planner and the obstacle MILP complete the city block
within the vehicle's limits, and a batch over planners gives one table. How
they compare (times, clearances, solve times) is measured in ``make bench``
(tests/bench/comparison.py), not assumed here.
"""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
import shapely

from ctgplan.cli.app import app
from ctgplan.missions import load_mission
from ctgplan.planner.lower_bound import shortest_path_ft
from ctgplan.planner.task_builder import obstacles_within
from ctgplan.planner.visibility import build_route
from ctgplan.reports.log.reader import read_log
from ctgplan.terrain.world import World

from .conftest import EXAMPLES, fly, runner
from .test_physics import TOL

FAST_TRAP = ("--set", "simulation.trapped_after_s=20", "--max-sim-s", "300")


def test_the_obstacle_milp_is_trapped_in_the_u_where_the_ctg_planner_completes(flown, tmp_path):
    f = fly(tmp_path / "milp", "u_trap.yaml", "--planner", "obstacle-milp", *FAST_TRAP)
    assert f.exit_code == 5, f.output
    s = f.summary
    assert s["outcome"] == "trapped" and s["planner"] == "obstacle-milp"
    assert s["reason"].startswith("no nearer GOAL by 25 ft for 20 s")
    assert s["mission_time_s"] < 150 and s["incursions"] == 0         # ended early, in the pocket
    x = f.states()
    # it stopped inside the U (between the arms, short of the base), facing the goal
    assert -310 < x[-1, 1] < 310 and 700 < x[-1, 0] < 1160
    assert s["model_size"]["n_binaries"]["max"] > 3 * 5 * 15          # 3 buildings x 5 faces x 15 steps
    ctg = flown("u_trap.yaml").summary
    assert ctg["outcome"] == "completed" and ctg["planner"] == "ctg"


@pytest.mark.parametrize("mission", ["u_trap.yaml", "city_block.yaml"])
def test_a_visibility_route_stays_clear_and_is_the_shortest_around_the_grown_obstacles(mission):
    world = World.from_mission(load_mission(EXAMPLES / mission))
    c = world.mission.params.ctg.clearance_ft
    start, goal = world.position_ft(world.mission.start), world.position_ft(world.mission.waypoints[-1])
    route = build_route(world.env, start, goal, c)
    path = route.path_to_goal(start)
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    line = shapely.LineString(path[:, :2])
    for core in route.cores:
        assert not line.intersects(core)
    grown = [shapely.buffer(fp, c, join_style="mitre") for fp in world.env.footprints]
    length = float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())
    assert length == pytest.approx(shortest_path_ft(start, goal, grown), rel=1e-6)
    assert length >= shortest_path_ft(start, goal, list(world.env.footprints))


def test_the_obstacle_milp_sees_the_obstacles_within_its_reach_grown_by_the_clearance():
    world = World.from_mission(load_mission(EXAMPLES / "u_trap.yaml"))
    x = np.zeros(9)
    x[2] = 60.0
    assert obstacles_within(world, x, 500.0, 20.0) == ()               # the U is 700 ft away
    got = obstacles_within(world, x, 2000.0, 20.0)
    assert len(got) == 3 and all(len(o) == 5 for o in got)             # 4 walls and the roof
    base = got[0]
    # BASE spans north 1160..1240: its south face, grown by 20 ft, at north 1140
    south = next(fc for fc in base if np.allclose(fc.normal, [-1, 0, 0]))
    assert -south.offset == pytest.approx(1160 - 20)


def test_a_batch_over_planners_gives_one_table_and_every_planner_flies_within_the_limits(flown, tmp_path):
    """The city block with the three planners: one row each; the visibility planner and the
    obstacle MILP complete it, with no incursion, inside the vehicle's limits."""
    r = runner.invoke(app, [
        "batch", str(EXAMPLES / "city_block.yaml"), "--out", str(tmp_path / "b"), "--jobs", "2",
        "--no-report", "--set", "ctg:guidance.planner=ctg", "--set", "milp:guidance.planner=obstacle-milp",
        "--set", "vis:guidance.planner=visibility"])
    assert r.exit_code == 0, r.output
    table = list(csv.DictReader(io.StringIO((tmp_path / "b" / "summary.csv").read_text())))
    assert [(t["set"], t["planner"], t["outcome"]) for t in table] == [
        ("ctg", "ctg", "completed"), ("milp", "obstacle-milp", "completed"), ("vis", "visibility", "completed")]
    for t in table:
        assert float(t["time_ratio"]) >= 1.0 and float(t["min_clearance_buildings_ft"]) > 0
        assert float(t["solve_p95_s"]) > 0 and int(float(t["binaries_max"])) > 0
    runs = {x["summary"]["planner"]: x for x in json.loads((tmp_path / "b" / "summary.json").read_text())["runs"]}
    assert runs["ctg"]["summary"]["mission_time_s"] == flown("city_block.yaml").summary["mission_time_s"]
    for planner, x in runs.items():
        s = x["summary"]
        assert s["incursions"] == 0, planner
        assert s["max_limit_ratio"] <= TOL and s["limits"]["plans_max_limit_ratio"] <= TOL, planner
    assert runs["visibility"]["summary"]["ctg_maps"] == 1      # the check before flight: no map flown
    # the obstacle MILP's model has its faces: 5 buildings x 5 faces x 15 steps at most
    assert 15 * 5 < runs["obstacle-milp"]["summary"]["model_size"]["n_binaries"]["max"] <= 16 + 15 * 25
    log = read_log(tmp_path / "b" / runs["obstacle-milp"]["run"] / "run.mcap")
    assert "obstacle_baseline" in {q["formulation"] for m in log.messages("/ctgplan/step") for q in m["solves"]}


L_AREA = """name: l-area
origin: {lat: 40.0, lon: -75.0}
terrain: {flat_alt_ft: 0}
vehicle: renegade
start: {north_ft: 100, east_ft: 100, alt_ft: 80, alt_ref: agl}
operating_area:
  - {outline_ft: [[0, 0], [0, 1200], [300, 1200], [300, 300], [1200, 300], [1200, 0]]}
waypoints:
  - {name: FAR, type: 1, north_ft: 1100, east_ft: 150, alt_ft: 80, alt_ref: agl}
  - {name: BACK, type: 1, north_ft: 150, east_ft: 1100, alt_ft: 80, alt_ref: agl}
"""


@pytest.mark.parametrize("planner", ["visibility", "obstacle-milp"])
def test_the_alternative_planners_keep_inside_an_l_shaped_operating_area(tmp_path, planner):
    # the straight way from FAR to BACK cuts the L's inner corner: outside the area
    (tmp_path / "l.yaml").write_text(L_AREA)
    r = runner.invoke(app, ["fly", str(tmp_path / "l.yaml"), "--out", str(tmp_path / "o"),
                            "--planner", planner, *FAST_TRAP])
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    # the obstacle MILP keeps its faces at the steps only, so it may cut a corner between
    # two closer than the clearance (exit 7, the breach named); it never leaves the area
    assert r.exit_code in ((0,) if planner == "visibility" else (0, 5, 7)), r.output
    assert s["incursions"] == 0, s.get("reason")
    if planner == "visibility":
        assert s["outcome"] == "completed" and s["clearance_breaches"] == 0
    x = np.concatenate([np.c_[m["north_ft"], m["east_ft"]] for m in read_log(tmp_path / "o" / "run.mcap")
                        .messages("/ctgplan/state")])
    area = shapely.Polygon([(0, 0), (0, 1200), (300, 1200), (300, 300), (1200, 300), (1200, 0)])
    assert shapely.contains_xy(area, x[:, 0], x[:, 1]).all()
