"""DTED and GeoTIFF heights equal the source array at posts; voids and gaps raise."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from ctgplan.missions.errors import TerrainCoverageError, TerrainFileError
from ctgplan.missions.geodesy import FT_PER_M, LocalFrame
from ctgplan.terrain.dem import DemTerrain, FlatTerrain, bilinear, read_dem

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
FRAME = LocalFrame(36.58, -84.17)


def make_terrain_module():
    spec = importlib.util.spec_from_file_location("make_terrain", EXAMPLES / "make_terrain.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def tif():
    return DemTerrain(read_dem(EXAMPLES / "terrain" / "jacksboro.tif"), FRAME)


@pytest.fixture(scope="module")
def dted():
    return DemTerrain(read_dem(EXAMPLES / "terrain" / "jacksboro_n36_w085.dt1"), FRAME)


def test_geotiff_heights_at_posts_equal_the_source_array(tif, jacksboro_array):
    z_m, _, _ = jacksboro_array
    north, east = tif.post_positions_ft()
    h = tif.height_ft(north, east)
    assert h.shape == z_m.shape
    np.testing.assert_allclose(h, z_m * FT_PER_M, atol=1e-6)


def test_dted_heights_at_posts_equal_the_source_array(dted, jacksboro_array):
    z_m, north_edge, west_edge = jacksboro_array
    mod = make_terrain_module()
    _, r0, c0 = mod.dted_tile()
    north, east = dted.post_positions_ft()
    sub = (slice(r0, r0 + z_m.shape[0]), slice(c0, c0 + z_m.shape[1]))
    h = dted.height_ft(north[sub], east[sub])
    np.testing.assert_allclose(h, z_m * FT_PER_M, atol=1e-6)
    # and the post of row 0, col 0 of the array is where the npz says (pixel centre)
    lat, lon = FRAME.to_geodetic(north[sub][0, 0], east[sub][0, 0])
    assert lat == pytest.approx(north_edge - 1 / 2400, abs=1e-9)
    assert lon == pytest.approx(west_edge + 1 / 2400, abs=1e-9)


def test_the_two_files_agree_between_posts(tif, dted):
    rng = np.random.default_rng(1)
    n = rng.uniform(-20_000, 20_000, 500)
    e = rng.uniform(-20_000, 20_000, 500)
    np.testing.assert_allclose(tif.height_ft(n, e), dted.height_ft(n, e), atol=1e-6)


def test_dted_voids_raise_and_are_nan_when_not_strict(dted):
    # the tile's south-west corner holds no data (void posts, -32767)
    north, east = dted.post_positions_ft()
    with pytest.raises(TerrainCoverageError, match="outside the terrain coverage or on a void"):
        dted.height_ft(north[-1, 0], east[-1, 0])
    assert np.isnan(dted.height_ft(north[-1, 0], east[-1, 0], strict=False))


def test_query_outside_coverage_raises_never_zero(tif):
    with pytest.raises(TerrainCoverageError) as info:
        tif.height_ft([0.0, 500_000.0], [0.0, 0.0])
    assert info.value.count == 1 and info.value.first_point_ft == (500_000.0, 0.0)


def test_nodata_values_of_the_file_are_voids(tmp_path):
    import rasterio
    from rasterio.transform import from_origin

    z = np.array([[10.0, 20.0], [-9999.0, 40.0]], np.float32)
    path = tmp_path / "small.tif"
    with rasterio.open(path, "w", driver="GTiff", width=2, height=2, count=1, dtype="float32",
                       crs="EPSG:4326", transform=from_origin(-84.17, 36.58, 0.001, 0.001),
                       nodata=-9999.0) as dst:
        dst.write(z, 1)
        dst.set_band_unit(1, "ft")
    grid = read_dem(path)
    assert np.isnan(grid.heights_ft[1, 0]) and grid.heights_ft[0, 1] == 20.0   # feet kept


def test_bilinear_is_exact_on_a_plane_and_nan_next_to_voids():
    r, c = np.mgrid[0:5, 0:6].astype(float)
    z = 3.0 * r - 2.0 * c + 7.0
    rows, cols = np.array([0.25, 3.5, 4.0]), np.array([0.5, 2.75, 5.0])
    np.testing.assert_allclose(bilinear(z, rows, cols), 3 * rows - 2 * cols + 7)
    z[2, 2] = np.nan
    out = bilinear(z, np.array([2.0, 1.5, 0.0]), np.array([3.0, 1.5, -0.1]))
    assert out[0] == pytest.approx(3 * 2 - 2 * 3 + 7)   # on a post next to the void: fine
    assert np.isnan(out[1]) and np.isnan(out[2])         # touches the void; outside


def test_unreadable_file_is_a_terrain_file_error(tmp_path):
    bad = tmp_path / "bad.tif"
    bad.write_text("not a raster")
    with pytest.raises(TerrainFileError, match="cannot read terrain"):
        read_dem(bad)


def test_flat_terrain_is_flat():
    assert FlatTerrain(12.5).height_ft([1, 2], [3, 4]).tolist() == [12.5, 12.5]


def test_the_script_reproduces_the_committed_files(tmp_path):
    mod = make_terrain_module()
    mod.main([str(tmp_path)])
    for name in ("jacksboro.tif", "jacksboro_n36_w085.dt1", "salish_sea.tif"):
        a = read_dem(tmp_path / name).heights_ft
        b = read_dem(EXAMPLES / "terrain" / name).heights_ft
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        np.testing.assert_array_equal(a[~np.isnan(a)], b[~np.isnan(b)])


SEA_FRAME = LocalFrame(48.10, -123.50)


def test_the_sea_floor_reads_as_the_sea_surface_unless_turned_off():
    grid = read_dem(EXAMPLES / "terrain" / "salish_sea.tif")
    sea, land = DemTerrain(grid, SEA_FRAME), DemTerrain(grid, SEA_FRAME, sea_level_floor=False)
    assert sea.has_sea and np.nanmin(grid.heights_ft) == pytest.approx(-1437 * FT_PER_M)
    # 21,000 ft north of Port Angeles: the strait, its floor about 160 ft below the surface
    north, east = np.array([21000.0, 0.0]), np.array([4000.0, 0.0])
    floor = land.height_ft(north, east)
    assert floor[0] < -150 and floor[1] > 150                      # sea floor; the shore
    np.testing.assert_allclose(sea.height_ft(north, east), [0.0, floor[1]])
    np.testing.assert_array_equal(sea.below_sea_level(north, east), [True, False])
    np.testing.assert_allclose(sea.dem_height_ft(north, east), floor)
    # outside the coverage: still an error, not a sea
    with pytest.raises(TerrainCoverageError):
        sea.height_ft(1e7, 0.0)
    assert np.isnan(sea.height_ft(1e7, 0.0, strict=False))


def test_a_web_mercator_dem_is_read_at_its_posts(tmp_path):
    # the coastal example is in EPSG:3857: its posts land on the source's lat/lon
    mod = make_terrain_module()
    z_m, x, y = mod.coastal_source()
    t = DemTerrain(read_dem(EXAMPLES / "terrain" / "salish_sea.tif"), SEA_FRAME, False)
    north, east = t.post_positions_ft()
    np.testing.assert_allclose(t.height_ft(north, east), z_m * FT_PER_M, atol=1e-6)
