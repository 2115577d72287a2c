"""``ctgplan validate``: each rule with a mission that breaks it; clean examples pass; fly refuses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()


def _edit(tmp_path: Path, base: str, *pairs: tuple[str, str], extra: str = "") -> Path:
    text = (EXAMPLES / base).read_text()
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new)
    out = tmp_path / base
    out.write_text(text + extra)
    if "terrain:" in text and "file:" in text:
        (tmp_path / "terrain").mkdir(exist_ok=True)
        for f in (EXAMPLES / "terrain").iterdir():
            (tmp_path / "terrain" / f.name).write_bytes(f.read_bytes())
    return out


def _findings(path: Path, *args: str):
    r = runner.invoke(app, ["validate", str(path), "--json", *args])
    return r.exit_code, json.loads(r.stdout)["findings"]


@pytest.mark.parametrize("mission", ["city_block.yaml", "city_block_over.yaml", "city_tour.yaml",
                                     "u_trap.yaml", "jacksboro.yaml"])
def test_examples_are_clean(mission):
    code, findings = _findings(EXAMPLES / mission, "--strict")
    assert code == 0 and findings == []


def test_waypoint_inside_a_building_and_a_goal_no_node_reaches(tmp_path):
    inside = _edit(tmp_path, "u_trap.yaml", ("north_ft: 1600, east_ft: 0, alt_ft: 60",
                                             "north_ft: 1200, east_ft: 0, alt_ft: 60"))
    code, f = _findings(inside)
    assert code == 4
    assert {(x["where"], x["field"], x["message"]) for x in f} == {
        ("waypoints[0] (GOAL)", "position", "inside building BASE")}
    # close the U: the goal inside it has no route
    boxed = _edit(tmp_path, "u_trap.yaml", ("north_ft: 1600, east_ft: 0, alt_ft: 60",
                                            "north_ft: 950, east_ft: 0, alt_ft: 60"),
                  extra="")
    text = boxed.read_text().replace("waypoints:", "  - {name: LID, north_ft: 690, east_ft: 0, "
                                     "length_ft: 80, width_ft: 700, height_ft: 400, heading_deg: 0}\nwaypoints:")
    boxed.write_text(text)
    code, f = _findings(boxed)
    assert code == 4 and len(f) == 1 and f[0]["message"].startswith("no CTG route")


def test_waypoint_in_a_no_fly_zone_below_ground_and_off_the_terrain(tmp_path):
    m = _edit(tmp_path, "jacksboro.yaml",
              ("{name: W1, type: 2, lat: 36.5920, lon: -84.1500, alt_ft: 150, alt_ref: agl}",
               "{name: W1, type: 2, lat: 36.5985, lon: -84.1420, alt_ft: 150, alt_ref: agl}"),
              ("{name: W4, type: 4, lat: 36.5750, lon: -84.1200, alt_ft: 150, alt_ref: agl}",
               "{name: W4, type: 4, lat: 36.5750, lon: -84.1200, alt_ft: 500, alt_ref: msl}"),
              ("{name: W5, type: 3, lat: 36.5720, lon: -84.1500, alt_ft: 300, alt_ref: agl}",
               "{name: W5, type: 3, lat: 37.5720, lon: -84.1500, alt_ft: 300, alt_ref: agl}"))
    code, f = _findings(m)
    assert code == 4
    msgs = {x["where"]: x["message"] for x in f if x["severity"] == "error"}
    assert msgs["waypoints[0] (W1)"] == "inside no-fly zone Z1"
    assert "below the ground" in msgs["waypoints[3] (W4)"]
    assert "outside the terrain's coverage" in msgs["waypoints[4] (W5)"]


def test_straight_legs_through_buildings_and_terrain(tmp_path):
    m = _edit(tmp_path, "u_trap.yaml", ("type: 1, north_ft: 1600", "type: 0, north_ft: 1600"))
    code, f = _findings(m)
    assert code == 4
    assert [(x["where"], x["message"]) for x in f] == [
        ("leg start -> GOAL", "a straight leg (types 0 and 3 ignore obstacles) crosses building BASE")]
    low = _edit(tmp_path, "jacksboro.yaml",
                ("{name: HOME, type: 0, lat: 36.5790, lon: -84.1680, alt_ft: 200, alt_ref: agl}",
                 "{name: HOME, type: 0, lat: 36.5790, lon: -84.1680, alt_ft: 10, alt_ref: agl}"),
                ("{name: W5, type: 3, lat: 36.5720, lon: -84.1500, alt_ft: 300, alt_ref: agl}",
                 "{name: W5, type: 3, lat: 36.5720, lon: -84.1500, alt_ft: 10, alt_ref: agl}"))
    code, f = _findings(low)
    assert code == 4
    assert any(x["where"] == "leg W5 -> HOME" and "crosses the terrain" in x["message"] for x in f)


def test_altitude_above_the_vehicle_ceiling(tmp_path):
    m = _edit(tmp_path, "u_trap.yaml", extra="planner:\n  vehicle: {ceiling_ft: 50}\n")
    code, f = _findings(m)
    assert code == 4
    assert [(x["where"], x["field"]) for x in f][:2] == [("start", "alt_ft"), ("waypoints[0] (GOAL)", "alt_ft")]
    assert "above the vehicle's ceiling (50 ft" in f[0]["message"]


def test_take_off_and_landing_consistency(tmp_path):
    air = _edit(tmp_path, "u_trap.yaml", ("name: u-trap", "name: u-trap\ntakeoff: normal"))
    code, f = _findings(air)
    assert code == 4 and f[0]["where"] == "takeoff" and "60 ft above the ground" in f[0]["message"]
    ground = _edit(tmp_path, "city_tour.yaml", ("takeoff: fast", "takeoff: none"))
    code, f = _findings(ground)
    assert code == 4
    assert [(x["severity"], x["where"]) for x in f] == [("error", "start"), ("warning", "landing")]


def test_close_passes_warn_and_fail_only_with_strict(tmp_path):
    # a simple hover leg passing 30 ft beside a building
    m = tmp_path / "close.yaml"
    m.write_text("name: close\nterrain: {flat_alt_ft: 0}\nstart: {north_ft: 0, east_ft: 80, alt_ft: 60}\n"
                 "buildings:\n  - {name: B, north_ft: 500, east_ft: 0, length_ft: 100, width_ft: 100, "
                 "height_ft: 400}\nwaypoints:\n  - {name: GOAL, type: 0, north_ft: 1000, east_ft: 80, "
                 "alt_ft: 60}\n")
    code, f = _findings(m)
    assert code == 0 and [x["severity"] for x in f] == ["warning"]
    assert f[0]["where"] == "leg start -> GOAL" and "from an obstacle" in f[0]["message"]
    code, _ = _findings(m, "--strict")
    assert code == 4
    r = runner.invoke(app, ["validate", str(m)])
    assert r.exit_code == 0 and "warning: leg start -> GOAL.position" in r.stderr


def test_fly_refuses_an_invalid_mission_unless_forced(tmp_path):
    m = _edit(tmp_path, "u_trap.yaml", ("type: 1, north_ft: 1600", "type: 0, north_ft: 1600"))
    r = runner.invoke(app, ["fly", str(m), "--out", str(tmp_path / "run"), "--max-sim-s", "5"])
    assert r.exit_code == 4 and "crosses building BASE" in r.stderr and "--force" in r.stderr
    assert not (tmp_path / "run" / "run.mcap").exists()
    r = runner.invoke(app, ["fly", str(m), "--out", str(tmp_path / "run"), "--max-sim-s", "5", "--force"])
    assert r.exit_code == 5 and (tmp_path / "run" / "run.mcap").exists()      # timed out, but flown


def test_legs_over_bathymetry_warn_and_the_floor_can_be_turned_off(tmp_path):
    code, f = _findings(EXAMPLES / "juan_de_fuca.yaml")
    assert code == 0
    water = [x for x in f if x["field"] == "terrain"]
    assert [x["where"] for x in water] == ["leg start -> W1", "leg W1 -> W2", "leg W2 -> HOME"]
    assert all(x["severity"] == "warning" and "flown as the sea surface" in x["message"]
               for x in water)
    assert "down to -161 ft MSL" in water[0]["message"]
    off = _edit(tmp_path, "juan_de_fuca.yaml", ("terrain: {file: terrain/salish_sea.tif}",
                                                "terrain: {file: terrain/salish_sea.tif, "
                                                "sea_level_floor: false}"))
    code, f = _findings(off)
    assert code == 0
    assert all("flown as ground: terrain.sea_level_floor is off" in x["message"]
               for x in f if x["field"] == "terrain")
    # --strict makes the warnings fail the check
    code, _ = _findings(EXAMPLES / "juan_de_fuca.yaml", "--strict")
    assert code != 0


POLY = """\
name: poly
origin: {lat: 34.6, lon: -117.3}
start: {north_ft: 0, east_ft: 0, alt_ft: 0}
takeoff: normal
buildings:
  - name: L
    height_ft: 200
    outline_ft: [[300, -200], [300, 200], [500, 200], [500, -100], [900, -100], [900, -200]]
operating_area:
  - {outline_ft: [[-300, -600], [-300, 600], [1500, 600], [1500, -600]]}
waypoints:
  - {name: A, type: 1, north_ft: WP_N, east_ft: WP_E, alt_ft: 60}
landing: normal
"""


@pytest.mark.parametrize("north, east, message", [
    (700, -150, "inside building L"),            # in the L's long arm
    (700, 100, None),                            # in the notch of the L: free
    (1400, 1000, "outside the operating area"),
])
def test_polygon_buildings_and_the_operating_area(tmp_path, north, east, message):
    path = tmp_path / "poly.yaml"
    path.write_text(POLY.replace("WP_N", str(north)).replace("WP_E", str(east)))
    code, f = _findings(path)
    if message is None:
        assert code == 0 and f == []
    else:
        assert code == 4 and [(x["where"], x["message"]) for x in f] == [("waypoints[0] (A)", message)]


def test_a_geojson_with_defaulted_heights_is_a_warning(tmp_path):
    (tmp_path / "b.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "id": "way/1", "properties": {"building": "yes"}, "geometry": {
            "type": "Polygon", "coordinates": [[[-117.299, 34.603], [-117.2985, 34.603],
                                                [-117.2985, 34.6035], [-117.299, 34.603]]]}}]}))
    path = tmp_path / "g.yaml"
    path.write_text(POLY.replace("WP_N", "100").replace("WP_E", "0")
                    + "obstacle_files: [{file: b.geojson, kind: buildings}]\n")
    code, f = _findings(path, "--strict")
    assert code == 4 and [x["message"] for x in f] == [
        "b.geojson: 1 of 1 buildings have no height or building:levels; they are 30 ft tall"]


def test_a_sight_turn_that_cannot_take_effect_is_a_warning(tmp_path):
    # turn: through is the default; another corridor turns it off
    m = _edit(tmp_path, "u_trap.yaml", extra="\nplanner:\n  local_goal: {corridor: line}\n")
    code, f = _findings(m)
    assert code == 0 and [(x["severity"], x["where"], x["field"]) for x in f] == [
        ("warning", "planner.local_goal", "turn")]
    assert "(here line)" in f[0]["message"]
    for extra in ("{turn: through}", "{turn: stop, corridor: line}", "{rule: disc}"):
        fine = _edit(tmp_path, "u_trap.yaml", extra=f"\nplanner:\n  local_goal: {extra}\n")
        assert _findings(fine) == (0, []), extra


def test_a_waypoint_nearer_a_building_than_the_clearance_and_one_below_the_terrain_clearance(tmp_path):
    # BASE's north face is at 1240 ft: 10 ft short of the 20 ft clearance
    near = _edit(tmp_path, "u_trap.yaml", ("north_ft: 1600, east_ft: 0, alt_ft: 60",
                                           "north_ft: 1250, east_ft: 0, alt_ft: 60"))
    code, f = _findings(near)
    assert code == 4
    assert [(x["severity"], x["where"], x["field"], x["message"]) for x in f] == [
        ("error", "waypoints[0] (GOAL)", "position",
         "10.0 ft from building BASE, nearer than planner.ctg.clearance_ft (20 ft)")]
    low = _edit(tmp_path, "u_trap.yaml", ("north_ft: 1600, east_ft: 0, alt_ft: 60",
                                          "north_ft: 1600, east_ft: 0, alt_ft: 22"))
    code, f = _findings(low)
    assert code == 0
    assert [(x["severity"], x["field"], x["message"]) for x in f if x["where"] == "waypoints[0] (GOAL)"] == [
        ("warning", "alt_ft", "22 ft above the ground, lower than planner.ctg.terrain_clearance_ft "
         "(30 ft): the leg is held to this height above the ground instead")]
