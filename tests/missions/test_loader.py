"""Mission files: every problem reported at once, with file, line, item and field."""

from __future__ import annotations

import textwrap

import pytest

from ctgplan.missions import MissionError, load_mission, parse_mission
from ctgplan.missions.model import AddNoFlyZone, AltRef, MoveWaypoint, StopPlanner, WaypointType

GOOD = textwrap.dedent("""\
    name: good
    origin: {lat: 36.58, lon: -84.17}
    start: {lat: 36.58, lon: -84.17, alt_ft: 0}
    buildings:
      - {name: B1, north_ft: 100, east_ft: 50, length_ft: 40, width_ft: 20, height_ft: 30, heading_deg: 30}
    no_fly_zones:
      - {name: Z1, lat: 36.59, lon: -84.16, radius_ft: 300}
    takeoff: fast
    waypoints:
      - {name: A, type: 1, north_ft: 1000, east_ft: 0, alt_ft: 100}
      - {name: B, type: 7, lat: 36.60, lon: -84.15, alt_ft: 1500, alt_ref: msl}
    landing: normal
    events:
      - {at_s: 30, stop_planner: true}
      - {at_s: 10, add_no_fly_zone: {name: Z2, north_ft: 0, east_ft: 500, radius_ft: 100}}
      - {at_s: 40, move_waypoint: {name: B, north_ft: 10, east_ft: 20}}
    planner: {ctg: {fast_speed_fps: 80, urban: {spacing_ft: 40}}}
""")


def problems(text: str) -> list[str]:
    with pytest.raises(MissionError) as info:
        parse_mission(text, file="m.yaml")
    return info.value.report().splitlines()


def test_good_mission_resolves_to_local_feet_and_frozen_types():
    m = parse_mission(GOOD, file="m.yaml")
    assert m.name == "good" and m.takeoff == "fast" and m.landing == "normal"
    assert [w.type for w in m.waypoints] == [WaypointType.URBAN_HOVER,
                                             WaypointType.TERRAIN_TRANSITION]
    assert m.waypoints[1].alt_ref == AltRef.MSL and m.start.alt_ref == AltRef.AGL
    # 0.02 deg of latitude north of the origin is about 7,290 ft (1 deg ~ 364,600 ft here)
    assert 7200 < m.waypoints[1].north_ft < 7350
    assert m.start.north_ft == pytest.approx(0.0, abs=1e-6)
    # events are sorted by time
    assert [e.at_s for e in m.events] == [10, 30, 40]
    assert isinstance(m.events[0].action, AddNoFlyZone)
    assert isinstance(m.events[1].action, StopPlanner)
    assert isinstance(m.events[2].action, MoveWaypoint)
    assert m.params.ctg.fast_speed_fps == 80 and m.params.ctg.urban.spacing_ft == 40
    assert m.params.ctg.slow_speed_fps == 40   # untouched default
    with pytest.raises(AttributeError):
        m.name = "x"  # frozen


def test_every_problem_is_reported_together_with_item_field_and_line():
    text = textwrap.dedent("""\
        name: bad
        start: {north_ft: 0, east_ft: 0}
        buildings:
          - {name: B1, north_ft: 0, east_ft: 0, length_ft: -5, width_ft: 10, height_ft: .nan}
          - {name: B1, north_ft: 0, east_ft: 0, length_ft: 5, width_ft: 10, height_ft: 10, colour: red}
        no_fly_zones:
          - {name: Z, north_ft: 0, east_ft: 0, radius_ft: -100}
        waypoints:
          - {name: E0, type: 8, north_ft: 10, east_ft: 10, alt_ft: 30}
          - {name: E1, type: 1, north_ft: 10, alt_ft: 30}
          - {name: E0, type: 1, north_ft: 10, east_ft: 3, alt_ft: 30}
          - {name: E3, type: 1, lat: 91, lon: 0, alt_ft: 30}
          - {name: E4, type: 1, north_ft: 1, east_ft: 1}
        planner: {ctg: {fast_speed_fps: -1, nonsense: 2}}
    """)
    got = problems(text)
    expect = [
        "m.yaml:4: buildings[0] (B1).length_ft = -5: expected a value greater than 0",
        "m.yaml:4: buildings[0] (B1).height_ft = nan: expected a finite number, not NaN or infinity",
        "m.yaml:5: buildings[1] (B1).name = 'B1': duplicate name: already used by buildings[0]",
        "m.yaml:5: buildings[1] (B1).colour: unknown key",
        "m.yaml:7: no_fly_zones[0] (Z).radius_ft = -100: expected a value greater than 0",
        "m.yaml:9: waypoints[0] (E0).type = 8: expected a waypoint type 0-7",
        "m.yaml:10: waypoints[1] (E1): north_ft and east_ft go together",
        "m.yaml:11: waypoints[2] (E0).name = 'E0': duplicate name: already used by waypoints[0]",
        "m.yaml:12: waypoints[3] (E3).lat = 91: expected a value less than or equal to 90",
        "m.yaml:13: waypoints[4] (E4).alt_ft: missing required field",
        "m.yaml:14: planner.ctg.fast_speed_fps = -1: expected a value greater than 0",
        "m.yaml:14: planner.ctg.nonsense: unknown parameter",
    ]
    for line in expect:
        assert any(g.startswith(line) or line in g for g in got), (line, got)
    assert len(got) == len(expect)


def test_unknown_key_suggests_the_close_one():
    text = GOOD.replace("radius_ft: 300", "raduis_ft: 300")
    got = problems(text)
    assert any("no_fly_zones[0] (Z1).raduis_ft: unknown key; did you mean 'radius_ft'?" in g
               for g in got)


def test_yaml_syntax_error_names_its_line():
    got = problems("name: x\nstart: {north_ft: 0, east_ft: 0\nwaypoints: []\n")
    assert len(got) == 1 and got[0].startswith("m.yaml:3: YAML syntax error")


def test_top_level_must_be_a_mapping():
    assert problems("- a\n- b\n") == ["m.yaml:1: expected a mapping at the top of the file, got list"]


def test_safe_loading_refuses_python_tags():
    got = problems("name: !!python/object/apply:os.system ['true']\n")
    assert "YAML" in got[0]


def test_event_references_are_checked_in_time_order():
    text = GOOD.replace("  - {at_s: 30, stop_planner: true}\n", textwrap.indent(textwrap.dedent("""\
        - {at_s: 5, remove_obstacle: Z2}
        - {at_s: 20, remove_obstacle: Z2}
        - {at_s: 21, delete_waypoint: NOPE}
        - {at_s: 23, set_parameters: {ctg: {slow_speed_fps: 0}}}
    """), "  "))
    got = problems(text)
    assert any("events[0].remove_obstacle = 'Z2': no building or no-fly zone" in g for g in got)
    assert not any("events[1].remove_obstacle" in g for g in got)   # Z2 exists at 20 s
    assert any("events[2].delete_waypoint = 'NOPE'" in g for g in got)
    assert any("events[3].set_parameters.ctg.slow_speed_fps = 0" in g for g in got)
    assert len(got) == 3


def test_an_event_has_exactly_one_action():
    text = GOOD.replace("{at_s: 30, stop_planner: true}",
                        "{at_s: 30, stop_planner: true, launch_planner: true}")
    assert problems(text) == [
        "m.yaml:14: events[0]: an event needs exactly one action of add_building, "
        "add_no_fly_zone, remove_obstacle, move_waypoint, insert_waypoint, delete_waypoint, "
        "set_parameters, stop_planner, launch_planner; got 2 (stop_planner, launch_planner)"]


def test_positions_in_lat_lon_need_an_origin():
    got = problems("name: x\nstart: {north_ft: 0, east_ft: 0}\n"
                   "waypoints: [{name: A, type: 0, lat: 10, lon: 10, alt_ft: 5}]\n")
    assert any("waypoints[0] (A): positions in lat/lon need an origin" in g for g in got)


def test_relative_paths_resolve_against_the_mission_folder(tmp_path, examples_dir):
    (tmp_path / "sub").mkdir()
    text = GOOD.replace("name: good\n", "name: good\nterrain: {file: ../dem.tif}\n")
    path = tmp_path / "sub" / "m.yaml"
    path.write_text(text)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    report = info.value.report()
    assert "terrain.file = '../dem.tif': terrain file not found" in report
    assert str(tmp_path / "dem.tif") in report
    (tmp_path / "dem.tif").write_bytes((examples_dir / "terrain" / "jacksboro.tif").read_bytes())
    assert load_mission(path).terrain.path == tmp_path / "dem.tif"


def test_vehicle_names_a_set_or_a_parameter_file(tmp_path):
    got = problems(GOOD.replace("name: good\n", "name: good\nvehicle: blackhawk\n"))
    assert any("vehicle = 'blackhawk': expected a built-in parameter set (renegade)" in g for g in got)
    (tmp_path / "p.yaml").write_text("ctg: {climb_speed_fps: 7.5}\n")
    path = tmp_path / "m.yaml"
    path.write_text(GOOD.replace("name: good\n", "name: good\nvehicle: p.yaml\n"))
    m = load_mission(path)
    assert m.params.ctg.climb_speed_fps == 7.5 and m.params.ctg.fast_speed_fps == 80


def test_missing_file_is_a_mission_error(tmp_path):
    with pytest.raises(MissionError, match="mission file not found"):
        load_mission(tmp_path / "nope.yaml")


def test_nan_anywhere_is_refused():
    got = problems(GOOD.replace("alt_ft: 100}", "alt_ft: .nan}"))
    assert any("waypoints[0] (A).alt_ft = nan: expected a finite number" in g for g in got)
    # and in a planner parameter, an infinity too
    got = problems(GOOD.replace("fast_speed_fps: 80", "fast_speed_fps: .inf"))
    assert any("planner.ctg.fast_speed_fps" in g for g in got), got


def test_names_with_control_characters_are_refused_and_never_printed_raw(tmp_path):
    from typer.testing import CliRunner

    from ctgplan.cli.app import app
    m = tmp_path / "n.yaml"
    m.write_text('name: "a\\e[31mb"\norigin: {lat: 60.17, lon: 24.94}\nterrain: {flat_alt_ft: 0}\n'
                 'vehicle: renegade\nstart: {north_ft: 0, east_ft: 0, alt_ft: 100, alt_ref: agl}\n'
                 'waypoints:\n  - {name: "W\\nerror: x", type: 1, north_ft: 100, east_ft: 0, '
                 'alt_ft: 100, alt_ref: agl}\n')
    r = CliRunner().invoke(app, ["validate", str(m)])
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 2 and "\x1b" not in r.output
    assert all("a name cannot hold control characters" in x for x in lines)
    assert "waypoints[0] (W?error: x).name" in lines[1]


def test_a_nul_byte_in_a_file_name_is_one_problem_not_a_crash(tmp_path):
    from typer.testing import CliRunner

    from ctgplan.cli.app import app
    m = tmp_path / "z.yaml"
    m.write_text('name: z\norigin: {lat: 60.17, lon: 24.94}\nterrain: {flat_alt_ft: 0}\nvehicle: renegade\n'
                 'start: {north_ft: 0, east_ft: 0, alt_ft: 100, alt_ref: agl}\n'
                 'obstacle_files: [{file: "a\\0b.geojson", kind: buildings}]\n'
                 'waypoints:\n  - {name: W, type: 1, north_ft: 100, east_ft: 0, alt_ft: 100, alt_ref: agl}\n')
    r = CliRunner().invoke(app, ["validate", str(m)])
    assert r.exit_code == 2 and "obstacle_files[0].file" in r.output and "control characters" in r.output
