"""Write the example terrain files from matplotlib's real DEMs.

matplotlib ships ``jacksboro_fault_dem.npz``: 344 x 403 posts of a USGS
3 arc-second DEM near Jacksboro, Tennessee, elevations in metres. Its ``ymin``
key is in fact the northern edge (the array's row 0); ``xmin``/``xmax`` and the
latitudes are pixel edges, so post centres sit exactly on the 3" lattice of a
DTED level 1 tile.

Outputs:

- ``jacksboro.tif``: the array as is, EPSG:4326, metres, LZW-compressed.
- ``jacksboro_n36_w085.dt1``: the whole DTED level 1 tile N36 W085
  (1201 x 1201 posts) with the array at its place and voids (-32767) elsewhere,
  as a real partial DTED cell looks.
- ``salish_sea.tif``: matplotlib's ``topobathy.npz``, topography and bathymetry
  (metres, -1437 to 2205) of the Olympic Peninsula, the Strait of Juan de Fuca
  and southern Vancouver Island, 48-50 N, 126-122 W. Its posts are uniform in
  Web Mercator (3,711 m apart; uniform in longitude, not in latitude), so the
  file is written in EPSG:3857 with the spacing and origin fitted to them.

Run ``python missions/examples/make_terrain.py [OUT_DIR]`` (``make terrain``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

POST_DEG = 1.0 / 1200.0  # 3 arc-seconds
TILE_LAT, TILE_LON = 36, -85  # south-west corner of the DTED tile


def jacksboro_source() -> tuple[np.ndarray, float, float]:
    """(elevation_m (rows, cols) int16, north edge lat, west edge lon)."""
    from matplotlib import cbook

    dem: Any = cbook.get_sample_data("jacksboro_fault_dem.npz")   # an NpzFile
    return np.asarray(dem["elevation"]), float(dem["ymin"]), float(dem["xmin"])


def write_geotiff(path: Path) -> Path:
    import rasterio
    from rasterio.transform import from_origin

    z, north, west = jacksboro_source()
    profile = dict(driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
                   dtype="int16", crs="EPSG:4326", nodata=-32767, compress="lzw",
                   transform=from_origin(west, north, POST_DEG, POST_DEG))
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
        dst.set_band_unit(1, "m")
        dst.update_tags(SOURCE="USGS 3 arc-second DEM via matplotlib jacksboro_fault_dem.npz")
    return path


def dted_tile() -> tuple[np.ndarray, int, int]:
    """The 1201 x 1201 tile array and where the source array sits in it (row, col)."""
    z, north, west = jacksboro_source()
    row0 = round(((TILE_LAT + 1) - (north - POST_DEG / 2)) / POST_DEG)
    col0 = round(((west + POST_DEG / 2) - TILE_LON) / POST_DEG)
    tile = np.full((1201, 1201), -32767, np.int16)
    tile[row0:row0 + z.shape[0], col0:col0 + z.shape[1]] = z
    return tile, row0, col0


def write_dted(path: Path) -> Path:
    import rasterio
    import rasterio.shutil
    from rasterio.transform import from_origin

    tile, _, _ = dted_tile()
    transform = from_origin(TILE_LON - POST_DEG / 2, TILE_LAT + 1 + POST_DEG / 2,
                            POST_DEG, POST_DEG)
    profile = dict(driver="GTiff", height=1201, width=1201, count=1, dtype="int16",
                   crs="EPSG:4326", transform=transform, nodata=-32767)
    with rasterio.Env(GDAL_PAM_ENABLED="NO"), rasterio.MemoryFile() as mem:
        with mem.open(**profile) as tmp:
            tmp.write(tile, 1)
        with mem.open() as tmp:
            rasterio.shutil.copy(tmp, path, driver="DTED")
    return path


def coastal_source() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(elevation_m (rows, cols) north row first, x_m of columns, y_m of rows) in EPSG:3857."""
    from matplotlib import cbook
    from pyproj import Transformer

    d: Any = cbook.get_sample_data("topobathy.npz")
    lon = np.asarray(d["longitude"], float) - 360.0
    lat = np.asarray(d["latitude"], float)
    to_merc = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)
    x, _ = to_merc.transform(lon, np.full_like(lon, lat.mean()))
    _, y = to_merc.transform(np.full_like(lat, lon.mean()), lat)
    return np.asarray(d["topo"])[::-1].astype(np.int16), np.asarray(x), np.asarray(y)[::-1]


def write_coastal(path: Path) -> Path:
    import rasterio
    from rasterio.transform import from_origin

    z, x, y = coastal_source()
    # least-squares lattice through the float32 post coordinates (noise ~ 10 m)
    dx = float(np.polyfit(np.arange(len(x)), x, 1)[0])
    dy = float(-np.polyfit(np.arange(len(y)), y, 1)[0])
    x0 = float(np.mean(x - dx * np.arange(len(x))))
    y0 = float(np.mean(y + dy * np.arange(len(y))))
    profile = dict(driver="GTiff", height=z.shape[0], width=z.shape[1], count=1, dtype="int16",
                   crs="EPSG:3857", compress="lzw",
                   transform=from_origin(x0 - dx / 2, y0 + dy / 2, dx, dy))
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
        dst.set_band_unit(1, "m")
        dst.update_tags(SOURCE="topography and bathymetry via matplotlib topobathy.npz")
    return path


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path(__file__).resolve().parent / "terrain"
    out.mkdir(parents=True, exist_ok=True)
    for p in (write_geotiff(out / "jacksboro.tif"), write_dted(out / "jacksboro_n36_w085.dt1"),
              write_coastal(out / "salish_sea.tif")):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
