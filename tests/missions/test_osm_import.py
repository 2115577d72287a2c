"""``ctgplan import-osm``: an extract written here with pyosmium, its heights by the Simple 3D
Buildings rules, holes kept, the box applied; hostile extracts refused; the result flown."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import shapely
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions.geodesy import FT_PER_M

osmium = pytest.importorskip("osmium")
runner = CliRunner()
LAT0, LON0 = 60.17, 24.94
D = 0.0002                     # about 22 m north, 11 m east


def _square(n0: float, e0: float, size: float = 1.0) -> list[tuple[float, float]]:
    """A closed ring (lon, lat) of a square ``size`` x D, its corner n0, e0 steps of D off the origin."""
    lat, lon = LAT0 + n0 * D, LON0 + e0 * 2 * D
    s = size * D
    return [(lon, lat), (lon + 2 * s, lat), (lon + 2 * s, lat + s), (lon, lat + s), (lon, lat)]


def write_extract(path: Path) -> None:
    nid = iter(range(1, 10_000))
    wid = iter(range(1, 1_000))

    def way(w, ring, tags):
        ids = []
        for lon, lat in ring[:-1]:
            ids.append(next(nid))
            w.add_node(osmium.osm.mutable.Node(id=ids[-1], location=(lon, lat), tags={}))
        k = next(wid)
        w.add_way(osmium.osm.mutable.Way(id=k, nodes=[*ids, ids[0]], tags=tags))
        return k

    with osmium.SimpleWriter(str(path)) as w:
        way(w, _square(0, 0), {"building": "yes", "height": "20"})                    # 1: tagged
        way(w, _square(0, 3), {"building": "office", "building:levels": "4",
                                "roof:height": "3 m", "name": "Levels"})                # 2: derived
        way(w, _square(0, 6), {"building": "yes"})                                     # 3: default
        way(w, _square(3, 0, 3.0), {"building": "yes", "height": "15"})                # 4: with a part
        way(w, _square(4, 1), {"building:part": "yes", "height": "60"})                # its tower
        way(w, _square(3, 6), {"building:part": "yes", "building:levels": "2",
                                "building:min_level": "1"})                            # a lone part
        way(w, _square(0, 9), {"building": "yes", "height": "tall"})                   # skipped
        way(w, _square(40, 40), {"building": "yes", "height": "9"})                    # outside the box
        outer = way(w, _square(8, 0, 3.0), {})
        inner = way(w, _square(9, 1), {})
        w.add_relation(osmium.osm.mutable.Relation(id=1, members=[("w", outer, "outer"),
                                                                  ("w", inner, "inner")],
                                                   tags={"type": "multipolygon", "building": "yes",
                                                         "height": "12", "name": "Courtyard"}))


@pytest.fixture(scope="module")
def extract(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("osm") / "town.osm.pbf"
    write_extract(path)
    return path


def _run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_heights_parts_holes_and_the_box(extract, tmp_path):
    out = tmp_path / "b.geojson"
    box = f"{LAT0 - D},{LON0 - D},{LAT0 + 20 * D},{LON0 + 40 * D}"
    r = _run("import-osm", extract, "--bbox", box, "--out", out, "--json")
    assert r.exit_code == 0, r.output
    said = json.loads(r.stdout)
    assert said["heights"] == {"tagged": 3, "derived": 2, "defaulted": 1}
    assert (said["buildings"], said["parts_merged"], said["skipped"]) == (6, 1, 1)
    doc = json.loads(out.read_text())
    assert doc["attribution"].startswith("(c) OpenStreetMap contributors")
    props = {f["id"]: f["properties"] for f in doc["features"]}
    assert props["way/1"]["height"] == 20.0 and props["way/1"]["height_source"] == "tagged"
    assert props["way/2"]["height"] == pytest.approx(4 * 10 / FT_PER_M + 3.0, abs=0.01)
    assert props["way/2"]["name"] == "Levels" and props["way/2"]["height_source"] == "derived"
    assert props["way/3"]["height"] == pytest.approx(30 / FT_PER_M, abs=0.01)
    assert props["way/4"]["height"] == 60.0          # its tower, inside it: not written again
    assert "way/5" not in props
    lone = props["way/6"]
    assert lone["height"] == pytest.approx(20 / FT_PER_M, abs=0.01)
    assert lone["min_height"] == pytest.approx(10 / FT_PER_M, abs=0.01)
    assert "way/7" not in props and "way/8" not in props
    court = next(f for f in doc["features"] if f["id"] == "relation/1")
    poly = shapely.geometry.shape(court["geometry"])
    assert len(poly.interiors) == 1 and court["properties"]["height"] == 12.0


def test_a_storey_and_a_default_of_ones_own(extract, tmp_path):
    out = tmp_path / "b.geojson"
    r = _run("import-osm", extract, "--out", out, "--json", "--storey-height-ft", 12,
             "--default-height-ft", 50)
    assert r.exit_code == 0, r.output
    props = {f["id"]: f["properties"] for f in json.loads(out.read_text())["features"]}
    assert props["way/2"]["height"] == pytest.approx(4 * 12 / FT_PER_M + 3.0, abs=0.01)
    assert props["way/3"]["height"] == pytest.approx(50 / FT_PER_M, abs=0.01)
    assert props["way/8"]["height"] == 9.0               # no box: every building


@pytest.mark.parametrize("make, message", [
    (lambda p: os.mkfifo(p), "not a regular file"),
    (lambda p: p.write_text("not an extract\n"), "not a readable OpenStreetMap extract"),
    (lambda p: os.symlink("/dev/zero", p), "not a regular file"),
])
def test_hostile_extracts_are_refused_in_one_line(tmp_path, make, message):
    bad = tmp_path / "bad.osm.pbf"
    make(bad)
    r = _run("import-osm", bad, "--out", tmp_path / "b.geojson")
    assert r.exit_code == 2 and message in r.output and len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "b.geojson").exists()


def test_bad_boxes_and_an_empty_box(extract, tmp_path):
    for box in ("1,2,3", "60.2,24,60.1,25", "a,b,c,d"):
        r = _run("import-osm", extract, "--bbox", box, "--out", tmp_path / "b.geojson")
        assert r.exit_code == 2 and "--bbox" in r.output
    r = _run("import-osm", extract, "--bbox", "10,10,11,11", "--out", tmp_path / "b.geojson")
    assert r.exit_code == 2 and "no buildings within --bbox" in r.output


def test_the_import_flies(extract, tmp_path):
    out = tmp_path / "town.geojson"
    assert _run("import-osm", extract, "--out", out).exit_code == 0
    mission = tmp_path / "town.yaml"
    # from south-west of the town, over and past the 60 m tower, to its far side
    mission.write_text(f"""name: town
origin: {{lat: {LAT0}, lon: {LON0}}}
terrain: {{flat_alt_ft: 0}}
vehicle: renegade
start: {{north_ft: -150, east_ft: -150, alt_ft: 120, alt_ref: agl}}
obstacle_files: [{{file: town.geojson, kind: buildings}}]
waypoints:
  - {{name: FAR, type: 1, north_ft: 450, east_ft: 450, alt_ft: 120, alt_ref: agl}}
""")
    r = _run("fly", mission, "--out", tmp_path / "run")
    assert r.exit_code == 0, r.output
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["clearance_breaches"] == 0
    assert s["clearance"]["buildings"]["min_ft"] >= 18.0
    assert np.isfinite(s["clearance"]["buildings"]["min_ft"])
