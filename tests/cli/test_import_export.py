"""import-plan (QGroundControl .plan, QGC WPL 110) and export (plan, GeoJSON, KML, CSV),
read back by independent readers, and the round trip plan -> mission -> fly -> plan."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import shapely
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions import load_mission
from ctgplan.missions.geodesy import FT_PER_M
from ctgplan.missions.outlines import outline_geometry
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import read_log

DATA = Path(__file__).resolve().parents[1] / "missions" / "data"
EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    out = tmp_path_factory.mktemp("imp") / "mojave.yaml"
    r = invoke("import-plan", DATA / "mojave.plan", "--out", out)
    return r, out


def test_a_qgc_plan_becomes_a_mission_that_loads(imported):
    r, out = imported
    assert r.exit_code == 0, r.output
    m = load_mission(out)
    got = [(w.name, int(w.type), round(w.alt_ft, 2), str(w.alt_ref)) for w in m.waypoints]
    assert got == [("WP2", 6, round(30 * FT_PER_M, 2), "agl"),      # 16, no hold: transition, frame 3
                   ("WP4", 1, round(35 * FT_PER_M, 2), "agl"),      # 16 with a 5 s hold: hover
                   ("WP6", 6, round(880 * FT_PER_M, 2), "msl"),     # frame 0: MSL
                   ("WP8", 1, round(30 * FT_PER_M, 2), "agl"),      # 19 loiter: hover
                   ("WP10", 1, round(30 * FT_PER_M, 2), "agl")]     # 21 land: over it, then land
    assert m.takeoff == "normal" and m.landing == "normal"
    assert m.params.takeoff.normal_height_ft == pytest.approx(30 * FT_PER_M, abs=0.01)
    assert m.terrain.flat_alt_ft == pytest.approx(850 * FT_PER_M, abs=0.01)
    circle, poly = m.no_fly_zones
    assert circle.outline is None and circle.radius_ft == pytest.approx(20 * FT_PER_M, abs=0.01)
    assert outline_geometry(poly.outline).area == pytest.approx(60 * 30 * FT_PER_M ** 2, rel=1e-3)
    assert outline_geometry(m.operating_area).area == pytest.approx(600 * 550 * FT_PER_M ** 2, rel=1e-3)


def test_every_item_not_imported_is_one_warning_line_in_sequence_order(imported):
    r, out = imported
    warnings = [ln.split("warning: ", 1)[1] for ln in r.output.splitlines() if "warning: " in ln]
    assert warnings == [
        "item 3: command 178 (DO_CHANGE_SPEED) has no meaning here: skipped",
        "item 4: command 16 (NAV_WAYPOINT) holds 5 s: imported as a hover waypoint, which the "
        "vehicle reaches at rest and leaves at once (a timed hold is not flown)",
        "item 5: command 2000 (IMAGE_START_CAPTURE) has no meaning here: skipped",
        "item 7: a survey item (a pattern QGroundControl expands) has no meaning here: skipped; "
        "expand it in QGroundControl first",
        "item 8: command 19 (NAV_LOITER_TIME) holds 10 s: imported as a hover waypoint, which the "
        "vehicle reaches at rest and leaves at once (a timed hold is not flown)",
        "item 9: command 177 (DO_JUMP) has no meaning here: skipped",
        "rally point 1: rally points have no meaning here: skipped",
        "rally point 2: rally points have no meaning here: skipped"]
    assert all(f"#   {w}" in out.read_text() for w in warnings)        # and in the file


def test_a_qgc_wpl_110_file_gives_the_same_waypoints(tmp_path, imported):
    out = tmp_path / "wpl.yaml"
    r = invoke("import-plan", DATA / "mojave.waypoints", "--out", out)
    assert r.exit_code == 0, r.output
    plan = load_mission(imported[1])
    wpl = load_mission(out)
    assert [(w.name, w.type, w.alt_ft, w.north_ft) for w in wpl.waypoints] == \
        [(w.name, w.type, w.alt_ft, pytest.approx(w.north_ft, abs=1e-6)) for w in plan.waypoints]
    assert "item 9: command 177 (DO_JUMP) has no meaning here" in r.output


def test_above_terrain_items_with_a_terrain_file_become_contour_waypoints(tmp_path):
    dem = EXAMPLES / "terrain" / "jacksboro.tif"
    plan = json.loads((DATA / "mojave.plan").read_text())
    plan["mission"]["plannedHomePosition"] = [36.35, -84.2, 400.0]
    plan["geoFence"] = {"circles": [], "polygons": [], "version": 2}
    plan["mission"]["items"] = [
        {"command": 22, "doJumpId": 1, "frame": 3, "params": [0, 0, 0, None, 36.35, -84.2, 40],
         "type": "SimpleItem", "autoContinue": True},
        {"command": 16, "doJumpId": 2, "frame": 10, "params": [0, 0, 0, None, 36.36, -84.2, 60],
         "type": "SimpleItem", "autoContinue": True},
        {"command": 16, "doJumpId": 3, "frame": 10, "params": [3, 0, 0, None, 36.37, -84.21, 60],
         "type": "SimpleItem", "autoContinue": True},
        {"command": 16, "doJumpId": 4, "frame": 3, "params": [3, 0, 0, None, 36.37, -84.22, 100],
         "type": "SimpleItem", "autoContinue": True}]
    src = tmp_path / "hills.plan"
    src.write_text(json.dumps(plan))
    out = tmp_path / "m" / "hills.yaml"
    r = invoke("import-plan", src, "--out", out, "--terrain", dem, "-e", "terrain")
    assert r.exit_code == 0, r.output
    m = load_mission(out)
    assert [int(w.type) for w in m.waypoints] == [5, 4, 2]
    assert str(m.waypoints[2].alt_ref) == "msl"          # relative to home over a DEM: home + 100 m
    assert m.waypoints[2].alt_ft == pytest.approx(500 * FT_PER_M, abs=0.01)
    assert m.terrain.path == dem.resolve()


@pytest.mark.parametrize("content, expected", [
    ("not json", "neither a QGroundControl plan"),
    ('{"fileType": "Mission"}', 'not a QGroundControl plan'),
    ('{"fileType": "Plan", "mission": {"plannedHomePosition": [1, 2, 3], "items": []}}',
     "the plan has no waypoint"),
    ('{"fileType": "Plan", "mission": {"plannedHomePosition": [100, 2, 3], "items": []}}',
     "out of range"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\n", "12 columns"),
    ('{"fileType": "Plan", "version": ' + "9" * 5000 + "}", "4300 digits"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t34.6\t-117.3\t850\t1\n"
     "1\t0\t3\t16\tnan\t0\t0\t0\tinf\t-117.3\t30\t1\n", "3: a column is not a finite number"),
])
def test_bad_plans_are_one_line_and_exit_2(tmp_path, content, expected):
    src = tmp_path / "bad.plan"
    src.write_text(content)
    r = invoke("import-plan", src, "--out", tmp_path / "m.yaml")
    assert r.exit_code == 2 and expected in r.output, r.output
    assert not (tmp_path / "m.yaml").exists()


def test_an_existing_mission_is_not_replaced_without_overwrite(tmp_path):
    out = tmp_path / "m.yaml"
    out.write_text("mine")
    r = invoke("import-plan", DATA / "mojave.plan", "--out", out)
    assert r.exit_code == 2 and "--overwrite" in r.output and out.read_text() == "mine"


@pytest.fixture(scope="module")
def flown(imported, tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    r = invoke("fly", imported[1], "--out", run)
    assert r.exit_code == 0, r.output
    log = read_log(run / "run.mcap")
    t = np.concatenate([m["t_s"] for m in log.messages("/ctgplan/state")])
    x = np.concatenate([rows(m) for m in log.messages("/ctgplan/state")])
    phase = np.concatenate([[m["phase"]] * len(m["t_s"]) for m in log.messages("/ctgplan/state")])
    return run, t, x, load_mission(imported[1]), phase


def export(run: Path, fmt: str, out: Path, *more: str) -> str:
    r = invoke("export", run, "--format", fmt, "--out", out, *more)
    assert r.exit_code == 0, r.output
    return out.read_text()


def test_csv_rows_are_the_truth_samples(flown, tmp_path):
    run, t, x, m, phase = flown
    rows = list(csv.DictReader(export(run, "csv", tmp_path / "t.csv").splitlines()))
    assert len(rows) == len(t)
    north, east = m.frame.to_local([float(r["lat_deg"]) for r in rows], [float(r["lon_deg"]) for r in rows])
    assert np.abs(north - x[:, 0]).max() < 0.01 and np.abs(east - x[:, 1]).max() < 0.01
    assert np.allclose([float(r["alt_msl_ft"]) for r in rows], x[:, 2], atol=1e-3)
    agl = np.array([float(r["alt_agl_ft"]) for r in rows])
    assert np.allclose(agl, x[:, 2] - m.terrain.flat_alt_ft, atol=1e-3)
    assert {r["phase"].split(":")[0] for r in rows} == {"takeoff", "leg", "landing"}
    assert [r["waypoint"] for r in rows][-1] == "WP10" and rows[0]["waypoint"] == "WP2"


def test_geojson_track_and_obstacles_read_back_with_json_and_shapely(flown, tmp_path):
    run, t, x, m, phase = flown
    doc = json.loads(export(run, "geojson", tmp_path / "t.geojson"))
    feats = {f["id"]: f for f in doc["features"]}
    track = np.array(feats["track"]["geometry"]["coordinates"])
    north, east = m.frame.to_local(track[:, 1], track[:, 0])
    assert len(track) == len(t) and np.abs(north - x[:, 0]).max() < 0.01
    assert np.allclose(track[:, 2] * FT_PER_M, x[:, 2], atol=0.01)
    assert {k for k in feats if k.startswith("waypoint/")} == {f"waypoint/{w.name}" for w in m.waypoints}
    zone = shapely.geometry.shape(feats["no_fly_zone/FENCE2"]["geometry"])
    assert zone.is_valid and zone.contains(shapely.Point(*m.frame.to_geodetic(
        m.no_fly_zones[1].north_ft, m.no_fly_zones[1].east_ft)[::-1]))


def test_kml_is_xml_with_the_3d_track_and_extruded_zones(flown, tmp_path):
    run, t, x, m, phase = flown
    root = ET.fromstring(export(run, "kml", tmp_path / "t.kml"))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    marks = {p.find("k:name", ns).text: p for p in root.iter("{http://www.opengis.net/kml/2.2}Placemark")}
    coords = marks["track"].find(".//k:coordinates", ns).text.split()
    assert len(coords) == len(t)
    alts = np.array([float(c.split(",")[2]) for c in coords])
    assert np.allclose(alts * FT_PER_M, x[:, 2], atol=0.05)
    assert marks["track"].find(".//k:altitudeMode", ns).text == "absolute"
    assert marks["no_fly_zone FENCE2"].find(".//k:extrude", ns).text == "1"


def test_exported_plan_follows_the_track_within_the_tolerance(flown, tmp_path):
    run, t, x, m, phase = flown
    plan = json.loads(export(run, "plan", tmp_path / "t.plan", "--tolerance-ft", "10"))
    items = plan["mission"]["items"]
    assert items[0]["command"] == 22 and items[-1]["command"] == 21
    route = [(it["params"][4], it["params"][5]) for it in items if it["command"] == 16]
    north, east = m.frame.to_local([p[0] for p in route], [p[1] for p in route])
    simplified = shapely.LineString(np.vstack([[m.start.north_ft, m.start.east_ft],
                                               np.column_stack([north, east])]))
    flown_line = shapely.LineString(x[:, :2])
    assert len(route) < len(t) / 10                                     # reduced
    # every vertex of the reduced route lies on (within 1 ft of) the flown track or on a waypoint
    wps = shapely.MultiPoint([(w.north_ft, w.east_ft) for w in m.waypoints])
    for p in shapely.points(np.column_stack([north, east])):
        assert min(flown_line.distance(p), wps.distance(p)) < 1.0
    # and the flown legs stay within the tolerance of it, but near a waypoint, where the
    # route goes through the waypoint itself and the vehicle within its arrival margin
    legs = x[phase == "leg", :2]
    d = shapely.distance(simplified, shapely.points(legs))
    near_wp = shapely.distance(wps, shapely.points(legs)) < m.params.guidance.transition_margin_h_ft + 5
    assert d[~near_wp].max() < 10.0 + 1e-6, d[~near_wp].max()
    assert d.max() < m.params.guidance.transition_margin_h_ft + 10.0


def test_round_trip_plan_mission_fly_plan_keeps_waypoints_and_fences(flown, tmp_path):
    run, _t, _x, m, _phase = flown
    export(run, "plan", tmp_path / "back.plan")
    r = invoke("import-plan", tmp_path / "back.plan", "--out", tmp_path / "back.yaml")
    assert r.exit_code == 0, r.output
    assert "holds" not in r.output                    # its hold marks hover points: no warning
    back = load_mission(tmp_path / "back.yaml")
    for w in m.waypoints:              # every waypoint is there, at its place, hover stays hover
        near = [b for b in back.waypoints if np.hypot(b.north_ft - w.north_ft, b.east_ft - w.east_ft) < 1.0]
        assert near, w.name
        assert near[0].name == w.name                 # the names ride in the plan's ctgplan.names
        assert near[0].type.hover == w.type.hover and near[0].alt_ft == pytest.approx(
            w.alt_ft if str(w.alt_ref) == "agl" else w.alt_ft - m.terrain.flat_alt_ft, abs=0.1)
    assert back.takeoff == "normal" and back.landing == "normal"
    assert [(z.outline is None, round(z.radius_ft, 1)) for z in back.no_fly_zones] == \
        [(z.outline is None, round(z.radius_ft, 1)) for z in m.no_fly_zones]
    a, b = outline_geometry(back.operating_area), outline_geometry(m.operating_area)
    assert a.symmetric_difference(b).area < 1e-6 * b.area


def test_plan_altitude_frames_say_the_same_altitudes(flown, tmp_path):
    run, _t, _x, m, _phase = flown
    ground = m.terrain.flat_alt_ft
    alts = {}
    for frame in ("relative", "msl", "terrain"):
        plan = json.loads(export(run, "plan", tmp_path / f"{frame}.plan", "--alt-frame", frame))
        items = plan["mission"]["items"]
        assert {it["frame"] for it in items} == {{"relative": 3, "msl": 0, "terrain": 10}[frame]}
        alts[frame] = np.array([it["params"][6] for it in items if it["command"] == 16])
    home_m = plan["mission"]["plannedHomePosition"][2]
    assert home_m == pytest.approx(ground / FT_PER_M, abs=1e-3)
    assert np.allclose(alts["msl"], alts["relative"] + home_m, atol=2e-3)
    assert np.allclose(alts["terrain"], alts["relative"], atol=2e-3)      # flat ground at home
    r = invoke("export", run, "--format", "plan", "--out", tmp_path / "x.plan", "--alt-frame", "agl")
    assert r.exit_code == 2 and "'agl' is not one of 'msl', 'relative', 'terrain'" in r.output
    assert not (tmp_path / "x.plan").exists()


def test_export_to_standard_output_writes_the_same_text_and_no_file(flown, tmp_path, monkeypatch):
    run = flown[0]
    monkeypatch.chdir(tmp_path)
    for fmt, ext in (("csv", "csv"), ("geojson", "geojson"), ("plan", "plan"), ("kml", "kml")):
        r = invoke("export", run, "--format", fmt, "--out", "-")
        assert r.exit_code == 0, r.output
        assert r.stdout == export(run, fmt, tmp_path / f"t.{ext}")
    assert not (tmp_path / "-").exists()
    r = invoke("export", run, "--format", "shapefile", "--out", "-")
    assert r.exit_code == 2 and "'shapefile' is not one of 'plan', 'geojson', 'kml', 'csv'" in r.output


def test_import_plan_sets_the_heights_of_obstacle_buildings_without_one(tmp_path):
    def square(lon, lat, props):
        d = 0.0002
        ring = [[lon, lat], [lon + d, lat], [lon + d, lat + d], [lon, lat + d], [lon, lat]]
        return {"type": "Feature", "properties": props, "geometry": {"type": "Polygon", "coordinates": [ring]}}
    city = tmp_path / "city.geojson"
    city.write_text(json.dumps({"type": "FeatureCollection", "features": [
        square(-117.305, 34.605, {"building": "yes", "name": "BARE"}),
        square(-117.306, 34.606, {"building": "yes", "name": "LEVELS", "building:levels": 3}),
        square(-117.307, 34.607, {"building": "yes", "name": "TAGGED", "height": 20})]}))
    out = tmp_path / "m.yaml"
    r = invoke("import-plan", DATA / "mojave.plan", "--out", out, "--obstacles", city,
               "--default-height-ft", 45, "--storey-height-ft", 11)
    assert r.exit_code == 0, r.output
    m = load_mission(out)
    heights = {b.name: round(b.height_ft, 2) for b in m.buildings}
    assert heights == {"BARE": 45.0, "LEVELS": 33.0, "TAGGED": round(20 * FT_PER_M, 2)}
    bad = invoke("import-plan", DATA / "mojave.plan", "--out", tmp_path / "n.yaml", "--obstacles", city,
                 "--default-height-ft", 0)
    assert bad.exit_code == 2 and not (tmp_path / "n.yaml").exists()


def test_a_plan_whose_mission_does_not_load_is_named_by_the_plan_and_its_item(tmp_path):
    plan = json.loads((DATA / "mojave.plan").read_text())
    item = next(it for it in plan["mission"]["items"] if it.get("command") == 16 and "params" in it)
    item["params"][6] = 1e9                                  # 1e9 m above home
    src = tmp_path / "alt.plan"
    src.write_text(json.dumps(plan))
    r = invoke("import-plan", src, "--out", tmp_path / "m.yaml")
    assert r.exit_code == 2 and not (tmp_path / "m.yaml").exists()
    line = r.output.strip()
    assert line.startswith(f"error: {src}: the plan gives a mission that does not load: waypoints[0] (WP")
    assert "m.yaml" not in line and "alt_ft" in line
