"""Polygon buildings in the Foxglove scene: extruded triangle lists (roof with its holes,
walls), and their outlines in the report's figures."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from typer.testing import CliRunner

from ctgplan.missions.geodesy import FT_PER_M
from ctgplan.reports.log.foxglove import prism


def test_a_courtyard_prism_has_the_roof_area_and_every_wall():
    ring = [(0, 0), (0, 300), (300, 300), (300, 0)]
    hole = [(100, 100), (100, 200), (200, 200), (200, 100)]
    geom = shapely.Polygon(ring, [hole])
    tri = prism(geom, 10.0, 90.0, Color(r=1, g=1, b=1, a=1))
    pts = np.array([[p.x, p.y, p.z] for p in tri.points]) * FT_PER_M      # back to feet
    assert len(pts) % 3 == 0
    t = pts.reshape(-1, 3, 3)
    roof = t[np.all(np.isclose(t[:, :, 2], 90.0), axis=1)]
    walls = t[~np.all(np.isclose(t[:, :, 2], 90.0), axis=1)]
    u, v = roof[:, 1, :2] - roof[:, 0, :2], roof[:, 2, :2] - roof[:, 0, :2]
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()
    assert area == pytest.approx(300 * 300 - 100 * 100, rel=1e-9)       # the courtyard left open
    assert len(walls) == 2 * (4 + 4)                                    # two triangles per edge
    assert set(np.round(walls[:, :, 2].ravel(), 6)) == {10.0, 90.0}
    # ENU: x is east, y is north
    assert pts[:, 0].max() == pytest.approx(300.0) and pts[:, 1].max() == pytest.approx(300.0)


def test_a_removed_obstacle_is_deleted_from_the_scene(tmp_path):
    """A SceneUpdate that leaves an entity out must also delete it."""
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader
    from typer.testing import CliRunner

    from ctgplan.cli.app import app

    from .conftest import EXAMPLES

    text = (EXAMPLES / "city_tour.yaml").read_text() + "  - {at_s: 3, remove_obstacle: A1}\n"
    mission = tmp_path / "m.yaml"
    mission.write_text(text)
    r = CliRunner().invoke(app, ["fly", str(mission), "--out", str(tmp_path / "run"),
                                 "--max-sim-s", "5"])
    assert r.exit_code in (0, 5, 7), r.output
    from ctgplan.reports.log.reader import read_log
    t0 = read_log(tmp_path / "run" / "run.mcap").anchor_ns
    with open(tmp_path / "run" / "run.mcap", "rb") as f:
        updates = [((m.log_time - t0) / 1e9, SceneUpdate.FromString(m.data))
                   for _s, _c, m in make_reader(f).iter_messages(topics=["/scene"])]
    first, after = updates[0][1], next(u for t, u in updates if t >= 3.0)
    assert "building/A1" in {e.id for e in first.entities} and not first.deletions
    assert "building/A1" not in {e.id for e in after.entities}
    assert [(d.id, d.type) for d in after.deletions] == [("building/A1", 0)]      # MATCHING_ID
    # the Map panel's GeoJSON is sent again without it
    import json

    from foxglove_schemas_protobuf.GeoJSON_pb2 import GeoJSON
    with open(tmp_path / "run" / "run.mcap", "rb") as f:
        maps = [((m.log_time - t0) / 1e9, json.loads(GeoJSON.FromString(m.data).geojson))
                for _s, _c, m in make_reader(f).iter_messages(topics=["/geojson"])]
    ids = [{ft["id"] for ft in fc["features"]} for _t, fc in maps]
    assert [t for t, _ in maps] == [t for t, _ in updates]
    assert "building/A1" in ids[0] and "building/A1" not in ids[-1] and "building/A2" in ids[-1]


def test_the_log_says_when_and_where_it_ran_in_its_metadata(flown):
    import platform

    f = flown("city_block.yaml")
    run = f.log.metadata["run"]
    assert run["host"] == platform.node() and run["started_utc"].startswith("20")
    assert "started_utc" not in f.summary and "host" not in f.summary


def test_log_times_are_real_instants_from_the_missions_start_utc(tmp_path):
    """Viewers show the flight at its UTC time: t = 0 is ``start_utc`` (or the run's start),
    every Foxglove stamp moves with the log time, and the payloads keep simulated time."""
    from datetime import UTC, datetime

    from mcap.reader import make_reader

    from ctgplan.cli.app import app
    from ctgplan.reports.log import topics as lt
    from ctgplan.reports.log.reader import read_log

    from .conftest import EXAMPLES

    start = datetime(2026, 12, 22, 9, 30, tzinfo=UTC)
    runs = {}
    for name, extra in (("fixed", "start_utc: 2026-12-22T09:30:00Z\n"), ("now", "")):
        mission = tmp_path / f"{name}.yaml"
        mission.write_text((EXAMPLES / "u_trap.yaml").read_text() + extra)
        before = datetime.now(UTC).timestamp()
        r = CliRunner().invoke(app, ["fly", str(mission), "--out", str(tmp_path / name), "--max-sim-s", "4"])
        assert r.exit_code in (0, 5), r.output
        runs[name] = (read_log(tmp_path / name / "run.mcap"), before)
    log, _ = runs["fixed"]
    assert log.anchor_ns == int(start.timestamp()) * 10**9
    assert log.metadata[lt.TIME_METADATA]["anchor_utc"].startswith("2026-12-22T09:30:00")
    with open(tmp_path / "fixed" / "run.mcap", "rb") as fh:
        msgs = list(make_reader(fh).iter_messages(topics=[lt.FIX, lt.STATE]))
    fixes = [(m.log_time, LocationFix.FromString(m.data)) for _s, c, m in msgs if c.topic == lt.FIX]
    assert fixes and all(at == f.timestamp.seconds * 10**9 + f.timestamp.nanos for at, f in fixes)
    first_state = next(m for _s, c, m in msgs if c.topic == lt.STATE)
    samples = log.messages(lt.STATE)[0]["t_s"]
    assert 0 < samples[0] < 1                                   # the payload: simulated time
    assert log.anchor_ns <= first_state.log_time <= log.anchor_ns + lt.ns(samples[-1])
    # without start_utc: the run's start; the deterministic topics are the same either way
    now, before = runs["now"]
    assert before - 1 <= now.anchor_ns / 1e9 <= datetime.now(UTC).timestamp()
    for topic in lt.DETERMINISTIC_TOPICS:
        assert now.messages(topic) == log.messages(topic), topic
