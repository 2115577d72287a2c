"""``ctgplan ctg-map`` as a user runs it: exit codes, messages and the files written."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()


@pytest.fixture(scope="module")
def city_products(tmp_path_factory):
    out = tmp_path_factory.mktemp("ctg")
    result = runner.invoke(app, ["ctg-map", str(EXAMPLES / "city_block.yaml"), "--out", str(out)])
    assert result.exit_code == 0, result.output + (result.stderr or "")
    return out, result


def test_writes_the_four_products(city_products):
    out, result = city_products
    for name in ("ctg.npz", "ctg.tif", "horizontal.png", "vertical.png"):
        assert (out / name).stat().st_size > 1000, name
        assert f"wrote {out / name}" in result.output
    assert not list(out.glob(".*part*"))            # no temporary file left behind


def test_a_folder_holding_a_map_is_replaced_only_with_overwrite(tmp_path):
    out = tmp_path / "ctg"
    args = ["ctg-map", str(EXAMPLES / "u_trap.yaml"), "--out", str(out)]
    assert runner.invoke(app, args).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "already holds a CTG map; use --overwrite" in r.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    r = runner.invoke(app, [*args, "--overwrite"])
    assert r.exit_code == 0 and sorted(p.name for p in out.iterdir()) == sorted(before)


def test_npz_holds_grid_axes_and_a_zero_at_the_goal(city_products):
    out, _ = city_products
    data = np.load(out / "ctg.npz")
    nl, ni, nj = data["cost_s"].shape
    assert (len(data["z_ft"]), len(data["north_ft"]), len(data["east_ft"])) == (nl, ni, nj)
    assert np.allclose(np.diff(data["north_ft"]), 25.0) and nl == 8
    assert str(data["waypoint"]) == "GOAL"
    goal = data["goal_ft"]
    assert goal.tolist() == pytest.approx([1150, 2300, 32.8])
    # nodes next to the goal cost one short arc; every finite cost is at least the
    # straight-line time at the fast speed
    finite = np.isfinite(data["node_cost_s"])
    h = np.linalg.norm(data["node_xyz_ft"][:, :2] - goal[:2], axis=1)
    assert finite.all() and (data["node_cost_s"] >= h / 100.0 - 1e-9).all()
    # blocked lattice points (inside the tall buildings) are NaN on every layer
    i = np.argmin(np.abs(data["north_ft"] - 1600))
    j = np.argmin(np.abs(data["east_ft"] - 1500))
    assert np.isnan(data["cost_s"][:, i, j]).all()


def test_geotiff_lands_in_its_utm_zone_in_seconds_with_one_nodata(city_products):
    import rasterio
    from pyproj import Transformer

    out, _ = city_products
    data = np.load(out / "ctg.npz")
    with rasterio.open(out / "ctg.tif") as src:
        assert src.count == len(data["z_ft"]) and src.crs.to_epsg() == 32611   # 34.6 N, 117.3 W
        assert src.units == ("s",) * src.count and src.nodata == -1.0
        assert src.res == pytest.approx((25 * 0.3048, 25 * 0.3048))
        band = src.read(1)
        assert not np.isnan(band).any() and (band[band != -1] >= 0).all()
        # lattice points well inside open space: the pixel at their UTM position holds their
        # cost (nearest neighbour: within a neighbour's difference)
        cost = data["cost_s"][0]
        lat0, lon0 = 34.6, -117.3
        to_geo = Transformer.from_crs(str(data["frame_proj4"]), "EPSG:4326", always_xy=True)
        to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32611", always_xy=True)
        rng = np.random.default_rng(0)
        ok = np.isfinite(cost)
        inner = ok[1:-1, 1:-1] & ok[:-2, 1:-1] & ok[2:, 1:-1] & ok[1:-1, :-2] & ok[1:-1, 2:]
        ii, jj = np.nonzero(inner)
        pick = rng.choice(len(ii), 50, replace=False)
        for i, j in zip(ii[pick] + 1, jj[pick] + 1):
            lon, lat = to_geo.transform(data["east_ft"][j], data["north_ft"][i])
            x, y = to_utm.transform(lon, lat)
            r, c = src.index(x, y)
            near = cost[i - 1:i + 2, j - 1:j + 2]
            assert np.nanmin(near) - 1e-3 <= band[r, c] <= np.nanmax(near) + 1e-3
        assert abs(lat - lat0) < 0.05 and abs(lon - lon0) < 0.05
        assert "ft MSL" in src.descriptions[0] and src.tags()["waypoint"] == "GOAL"


def test_geotiff_in_the_local_frame_is_the_lattice_itself(tmp_path):
    import rasterio

    out = tmp_path / "local"
    r = runner.invoke(app, ["ctg-map", str(EXAMPLES / "u_trap.yaml"), "--out", str(out), "--crs", "local"])
    assert r.exit_code == 0, r.output
    data = np.load(out / "ctg.npz")
    with rasterio.open(out / "ctg.tif") as src:
        assert "Azimuthal_Equidistant" in src.crs.to_wkt()
        expect = np.where(np.isfinite(data["cost_s"][0]), data["cost_s"][0], -1.0)[::-1]
        np.testing.assert_allclose(src.read(1), expect.astype(np.float32))
        x, y = src.xy(0, 0)
        assert (y, x) == pytest.approx((data["north_ft"][-1], data["east_ft"][0]))
    r = runner.invoke(app, ["ctg-map", str(EXAMPLES / "u_trap.yaml"), "--out", str(tmp_path / "b"),
                            "--crs", "EPSG:nope"])
    assert r.exit_code == 2 and "--crs 'EPSG:nope'" in r.stderr and not (tmp_path / "b").exists()


def test_pngs_decode_at_a_useful_size(city_products):
    from matplotlib import image

    out, _ = city_products
    for name in ("horizontal.png", "vertical.png"):
        img = image.imread(out / name)
        assert img.shape[0] > 400 and img.shape[1] > 600
        assert img[..., :3].std() > 0.05          # not a blank canvas


def test_layers_and_slices_can_be_chosen(tmp_path):
    result = runner.invoke(app, ["ctg-map", str(EXAMPLES / "city_block_over.yaml"), "-o",
                                 str(tmp_path), "--z", "60", "--x", "600", "--x", "900"])
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "horizontal.png").exists() and (tmp_path / "vertical.png").exists()


def test_invalid_mission_exits_2_listing_every_problem(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(textwrap.dedent("""\
        name: bad
        start: {north_ft: 0, east_ft: 0}
        waypoints:
          - {name: A, type: 9, north_ft: 0, east_ft: 0, alt_ft: 10}
          - {name: B, type: 1, north_ft: 0, east_ft: 0, alt_ft: 10, speed: 3}
    """))
    result = runner.invoke(app, ["ctg-map", str(bad)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert lines[0].startswith(f"{bad}:4: waypoints[0] (A).type = 9: expected a waypoint type 0-7")
    assert lines[1] == f"{bad}:5: waypoints[1] (B).speed: unknown key"
    assert "Traceback" not in result.stderr


def test_unknown_waypoint_and_unmapped_type_exit_2(tmp_path):
    result = runner.invoke(app, ["ctg-map", str(EXAMPLES / "city_block.yaml"), "-w", "NOPE",
                                 "-o", str(tmp_path)])
    assert result.exit_code == 2 and "no waypoint named 'NOPE'" in result.stderr
    result = runner.invoke(app, ["ctg-map", str(EXAMPLES / "jacksboro.yaml"), "-w", "HOME",
                                 "-o", str(tmp_path)])
    assert result.exit_code == 2 and "flown without a cost-to-go map" in result.stderr
    result = runner.invoke(app, ["ctg-map", str(EXAMPLES / "city_block.yaml"), "-e", "sea"])
    assert result.exit_code == 2 and "--environment" in result.stderr


def test_too_large_a_window_exits_3_naming_the_limit(tmp_path):
    text = (EXAMPLES / "city_block.yaml").read_text() + "planner: {ctg: {max_window_area_ft2: 1.0e6}}\n"
    path = tmp_path / "m.yaml"
    path.write_text(text)
    result = runner.invoke(app, ["ctg-map", str(path), "-o", str(tmp_path / "o")])
    assert result.exit_code == 3
    assert result.stderr.startswith("error: CTG window") and "max_window_area_ft2" in result.stderr
    assert not (tmp_path / "o").exists()


def test_debug_shows_the_traceback(tmp_path):
    result = runner.invoke(app, ["--debug", "ctg-map", str(tmp_path / "missing.yaml")])
    assert result.exit_code == 2 and "Traceback" in result.stderr
    assert "mission file not found" in result.stderr


def test_version_and_help():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.startswith("ctgplan ")
    result = runner.invoke(app, ["ctg-map", "--help"])
    assert result.exit_code == 0 and "Examples" in result.output and "--waypoint" in result.output


def test_quiet_prints_nothing_on_success(tmp_path):
    result = runner.invoke(app, ["-q", "ctg-map", str(EXAMPLES / "city_block_over.yaml"),
                                 "-o", str(tmp_path)])
    assert result.exit_code == 0 and result.output == ""
