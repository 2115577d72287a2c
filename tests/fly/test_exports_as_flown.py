"""Exports from the world as flown: obstacles events add or remove carry their times, the KML
is styled and timed (read back with fastkml), the plan fences them and says when."""

from __future__ import annotations

import json
import warnings
from datetime import UTC, datetime

import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app

runner = CliRunner()


@pytest.fixture(scope="module")
def tour(flown, tmp_path_factory):
    f = flown("city_tour.yaml")
    assert f.exit_code == 0, f.output
    out = tmp_path_factory.mktemp("exports")
    files = {}
    for fmt in ("geojson", "kml", "plan"):
        r = runner.invoke(app, ["export", str(f.out), "-f", fmt, "-o", str(out / f"t.{fmt}")])
        assert r.exit_code == 0, r.output
        files[fmt] = (out / f"t.{fmt}").read_text()
    return f, files


def _instant(f, t_s: float) -> datetime:
    return datetime.fromtimestamp((f.log.anchor_ns + round(t_s * 1e9)) / 1e9, UTC)


def _close(a: datetime, b: datetime) -> bool:
    return abs((a - b).total_seconds()) <= 1e-3            # KML times are written to the ms


def test_geojson_holds_the_pop_up_building_from_its_time(tour):
    f, files = tour
    feats = {x["id"]: x["properties"] for x in json.loads(files["geojson"])["features"]}
    assert feats["building/POP"]["from_s"] == 46.0 and "until_s" not in feats["building/POP"]
    assert feats["building/A1"]["from_s"] == 0.0 and feats["building/POP"]["height_ft"] == 400.0


def test_kml_has_styles_a_timed_track_and_timespans_as_google_earth_reads_them(tour):
    f, files = tour
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                  # fastkml: "lxml missing" (pretty print)
        from fastkml import kml
        doc = kml.KML.from_string(files["kml"].encode()).features[0]
    styles = {s.id for s in doc.styles}
    assert styles == {"track", "building", "no_fly_zone", "waypoint"}
    marks = {p.name: p for p in doc.features}
    assert all(p.style_url.url.lstrip("#") in styles for p in marks.values())
    pop = marks["building POP"]
    assert _close(pop.times.begin.dt, _instant(f, 46.0)) and pop.times.end is None
    assert marks["building A1"].times is None                      # there from the start
    track = marks["track (timed)"].kml_geometry
    whens = [item.when.dt for item in track.track_items]
    t = [float(x) for m in f.log.messages("/ctgplan/state") for x in m["t_s"]]
    assert len(whens) == len(t) and _close(whens[0], _instant(f, t[0])) and _close(whens[-1], _instant(f, t[-1]))


def test_the_plan_fences_the_pop_up_building_and_says_when(tour):
    f, files = tour
    plan = json.loads(files["plan"])
    assert plan["ctgplan"]["notes"] == ["building POP: from t = 46 s (events of the mission)"]
    assert len(plan["geoFence"]["polygons"]) == 3              # A1, A2 and POP
