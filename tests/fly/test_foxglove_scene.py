"""The complete Foxglove scene in the Jacksboro log (track, terrain, CTG grids,
GeoJSON, labels, fixes with velocity) and the shipped layout."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.GeoJSON_pb2 import GeoJSON
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions.geodesy import FT_PER_M
from ctgplan.reports.analysis.run_data import load_world
from ctgplan.reports.analysis.summary import track
from ctgplan.reports.files.layout import layout
from ctgplan.reports.log import topics as lt
from ctgplan.reports.log.schemas import schema_of

from .test_log_schemas import viewer_fields

DECODERS = {"/track": SceneUpdate, "/terrain": SceneUpdate, "/scene": SceneUpdate, "/ctg": Grid,
            "/geojson": GeoJSON, "/vehicle/fix": LocationFix}


@pytest.fixture(scope="module")
def jacksboro(flown):
    f = flown("jacksboro.yaml")
    got: dict[str, list] = {t: [] for t in DECODERS}
    with open(f.out / "run.mcap", "rb") as fh:
        for _s, ch, m in make_reader(fh).iter_messages(topics=list(DECODERS)):
            got[ch.topic].append(((m.log_time - f.log.anchor_ns) / 1e9,
                                  DECODERS[ch.topic].FromString(m.data)))
    return f, got


def _enu_ft(points) -> np.ndarray:
    """Foxglove ENU metres back to (north, east, up) feet."""
    return np.array([[p.y, p.x, p.z] for p in points]) * FT_PER_M


def test_the_track_lines_are_the_flown_truth(jacksboro):
    f, got = jacksboro
    tr = track(f.log.topics)
    lines = got["/track"]
    assert len(lines) == len(f.log.messages(lt.STATE))
    ids = [u.entities[0].id for _t, u in lines]
    assert ids == [f"track/{k}" for k in range(len(lines))]           # one entity per step, kept
    pts = [_enu_ft(u.entities[0].lines[0].points) for _t, u in lines]
    for a, b in zip(pts[:-1], pts[1:]):
        assert np.allclose(a[-1], b[0])                                  # each starts where one ended
    flown = np.vstack([pts[0]] + [p[1:] for p in pts[1:]])
    assert np.allclose(flown, tr.x[:, :3], atol=1e-6)


def test_the_terrain_mesh_is_the_dem_under_the_mission(jacksboro):
    f, got = jacksboro
    (t, update), = got["/terrain"]
    assert t == 0.0
    mesh = update.entities[0].triangles[0]
    xyz = _enu_ft(mesh.points)
    idx = np.asarray(mesh.indices)
    assert len(idx) % 3 == 0 and len(idx) > 10_000 and idx.max() < len(xyz)
    assert len(mesh.colors) == len(xyz)
    # heights are the DEM's at those points (the Jacksboro fault's ridges: hundreds of ft)
    world, why = load_world(f.log)
    assert world is not None, why
    used = np.unique(idx)
    dem = world.terrain.height_ft(xyz[used, 0], xyz[used, 1], strict=False)
    assert np.allclose(xyz[used, 2], dem, atol=0.01)
    assert xyz[used, 2].max() - xyz[used, 2].min() > 300
    # the mesh covers the whole flown track
    tr = track(f.log.topics)
    assert xyz[:, 0].min() < tr.x[:, 0].min() and xyz[:, 0].max() > tr.x[:, 0].max()
    assert xyz[:, 1].min() < tr.x[:, 1].min() and xyz[:, 1].max() > tr.x[:, 1].max()


def test_each_ctg_map_computed_is_a_grid_with_one_field_per_layer(jacksboro):
    f, got = jacksboro
    maps = f.log.messages(lt.MAP)
    grids = got["/ctg"]
    assert [t for t, _ in grids] == [m["t_s"] for m in maps] and len(grids) >= 2
    for _t, g in grids:
        nl = len(g.fields)
        assert nl >= 2 and all(fl.name.startswith("z_") and fl.name.endswith("ft") for fl in g.fields)
        a = np.frombuffer(g.data, "<f4").reshape(-1, g.column_count, nl)
        assert g.row_stride == g.column_count * nl * 4 and a.shape[0] * g.row_stride == len(g.data)
        costs = a[np.isfinite(a)]
        assert costs.min() >= 0 and 0.02 < np.isnan(a).mean() < 0.98   # blocked / unreachable as NaN


def test_geojson_for_the_map_panel_and_labels_in_the_scene(jacksboro):
    f, got = jacksboro
    _t, first = got["/geojson"][0]
    fc = json.loads(first.geojson)
    kinds = [ft["properties"]["kind"] for ft in fc["features"]]
    names = {ft["properties"]["name"] for ft in fc["features"] if ft["properties"]["kind"] == "waypoint"}
    assert kinds.count("waypoint") == len(names) >= 5 and "building" in kinds
    lon, lat = fc["features"][0]["geometry"]["coordinates"][:2]
    world, _ = load_world(f.log)
    wp = world.mission.waypoints[0]
    want = world.mission.frame.to_geodetic(wp.north_ft, wp.east_ft)         # (lat, lon)
    assert (lat, lon) == pytest.approx((float(want[0]), float(want[1])), abs=1e-7)
    assert -84.4 < lon < -84.0 and 36.0 < lat < 36.6                # Jacksboro, Tennessee
    _t, scene = got["/scene"][0]
    texts = {e.id: [x.text for x in e.texts] for e in scene.entities}
    assert all(texts[f"waypoint/{n}"] == [n] for n in names)
    assert any(v for k, v in texts.items() if k.startswith("building/"))


def test_fixes_carry_velocity_and_heading(jacksboro):
    f, got = jacksboro
    tr = track(f.log.topics)
    fixes = [fx for _t, fx in got["/vehicle/fix"]]
    assert len(fixes) == len(tr.t)
    v = np.array([[fx.velocity.x, fx.velocity.y, fx.velocity.z] for fx in fixes]) * FT_PER_M
    assert np.allclose(v, tr.x[:, [4, 3, 5]], atol=1e-6)            # ENU: east, north, up
    k = int(np.argmax(np.hypot(tr.x[:, 3], tr.x[:, 4])))
    assert fixes[k].HasField("heading")
    assert fixes[k].heading == pytest.approx(math.atan2(tr.x[k, 4], tr.x[k, 3]))


def _leaves(node) -> list[str]:
    return [node] if isinstance(node, str) else _leaves(node["first"]) + _leaves(node["second"])


def test_the_layout_plots_fields_that_exist_and_every_panel_is_placed(tmp_path):
    lay = layout()
    assert sorted(_leaves(lay["layout"])) == sorted(lay["configById"])
    kinds = {pid.split("!")[0] for pid in lay["configById"]}
    assert {"3D", "map", "Plot", "RosOut"} <= kinds
    fields = {t: set(viewer_fields(schema_of(t))) for t in lt.JSON_TOPICS}
    paths = [p["value"] for pid, cfg in lay["configById"].items() if pid.startswith("Plot!")
             for p in cfg["paths"]]
    assert len(paths) >= 8
    for path in paths:
        topic = max((t for t in lt.JSON_TOPICS if path.startswith(t + ".")), key=len)
        # an element of an array of numbers (field[0]) is the array's field (field[])
        assert re.sub(r"\[\d+\]", "[]", path[len(topic) + 1:]) in fields[topic], path
    # every panel titled in the keys the viewers read (Foxglove's and Lichtblick's panel
    # title hooks read ``foxglovePanelTitle`` / ``lichtblickPanelTitle``, not ``title``)
    for cfg in lay["configById"].values():
        assert "title" not in cfg and cfg["foxglovePanelTitle"] == cfg["lichtblickPanelTitle"] != ""
    assert "0 optimal" in lay["configById"]["Plot!status"]["foxglovePanelTitle"]
    three_d = lay["configById"]["3D!ctgplan"]
    assert three_d["followTf"] == "vehicle" and {"/scene", "/track", "/terrain", "/plan"} <= set(
        three_d["topics"])
    # through the CLI: written whole, never over a file without --overwrite
    out = tmp_path / "layout.json"
    r = CliRunner().invoke(app, ["layout", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert json.loads(out.read_text()) == lay
    r = CliRunner().invoke(app, ["layout", "--out", str(out)])
    assert r.exit_code == 2 and "--overwrite" in r.stderr
    # - is standard output: the same JSON, and no file called "-"
    r = CliRunner().invoke(app, ["layout", "--out", "-"], catch_exceptions=False)
    assert r.exit_code == 0 and json.loads(r.stdout) == lay and not Path("-").exists()
