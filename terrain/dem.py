"""Elevation: DTED (.dt0/.dt1/.dt2) and GeoTIFF through rasterio, and flat ground.

Heights are stored and returned in feet MSL. Voids (-32767, DTED's void value,
and the file's own nodata) are NaN in the grid. Queries are bilinear on the
file's own posts (pixel centres), reached from the local frame by one pyproj
transform, so a height at a post equals the file's value exactly; a query
outside the coverage or touching a void raises :class:`TerrainCoverageError`
(or returns NaN with ``strict=False``), never a silent 0 ft.

Water: coastal DEMs hold the sea floor (bathymetry) as heights below 0 ft MSL.
With ``sea_level_floor`` (the default) the ground is never below the sea
surface: a height below 0 ft reads as 0 ft, for every user of the terrain (CTG
maps, contour legs, AGL altitudes, the monitor, validate). Land below sea level
(the Dead Sea shore, polders) needs it off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from affine import Affine
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Transformer

from ..missions.errors import TerrainCoverageError, TerrainFileError
from ..missions.geodesy import FT_PER_M, LocalFrame
from ..missions.model import TerrainSource

DTED_VOID = -32767
_FEET_UNITS = {"ft", "foot", "feet", "international foot", "us survey foot", "ftus"}
_METRE_UNITS = {"", "m", "metre", "meter", "metres", "meters"}


@dataclass(frozen=True)
class ElevationGrid:
    """A DEM as read from its file: ``heights_ft`` (rows, cols), NaN on voids.

    ``transform`` maps (col, row) of pixel corners to the CRS; posts are the
    pixel centres (GDAL's convention for DTED and for point-sampled GeoTIFFs).
    """

    heights_ft: NDArray[np.float64]
    transform: Affine
    crs_wkt: str
    source: str

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.heights_ft.shape
        return int(rows), int(cols)


def read_dem(path: str | Path, vertical_units: str | None = None) -> ElevationGrid:
    """Read band 1 of a GeoTIFF or DTED file into an :class:`ElevationGrid`."""
    import rasterio
    from rasterio.errors import RasterioError

    path = Path(path)
    try:
        with rasterio.open(path) as src:
            data = src.read(1).astype(np.float64)
            nodata, transform, crs = src.nodata, src.transform, src.crs
            file_units = (src.units[0] or "").strip().lower() if src.units else ""
    except (RasterioError, OSError) as exc:
        raise TerrainFileError(f"{path}: cannot read terrain: {exc}") from None
    if crs is None:
        raise TerrainFileError(f"{path}: terrain file has no coordinate reference system")
    if transform.b != 0 or transform.d != 0:
        raise TerrainFileError(f"{path}: rotated rasters are not supported")
    units = vertical_units or file_units
    if units.lower() in _FEET_UNITS:
        scale = 1.0
    elif units.lower() in _METRE_UNITS:
        scale = FT_PER_M
    else:
        raise TerrainFileError(f"{path}: unknown vertical units {units!r}; set "
                               "terrain.vertical_units to m or ft")
    void = data == DTED_VOID
    if nodata is not None and not np.isnan(nodata):
        void |= data == nodata
    void |= ~np.isfinite(data)
    heights = np.where(void, np.nan, data * scale)
    return ElevationGrid(heights, transform, crs.to_wkt(), str(path))


@dataclass(frozen=True)
class FlatTerrain:
    """Flat ground at ``alt_ft`` MSL, everywhere (urban missions)."""

    alt_ft: float = 0.0

    def height_ft(self, north_ft: ArrayLike, east_ft: ArrayLike, strict: bool = True) -> NDArray:
        north, east = np.broadcast_arrays(np.asarray(north_ft, float), np.asarray(east_ft, float))
        return np.full(north.shape, float(self.alt_ft))


@dataclass(frozen=True)
class DemTerrain:
    """An :class:`ElevationGrid` seen from a mission's local frame."""

    grid: ElevationGrid
    frame: LocalFrame
    sea_level_floor: bool = True
    _to_grid: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        tr = Transformer.from_crs(self.frame.crs, CRS.from_wkt(self.grid.crs_wkt), always_xy=True)
        object.__setattr__(self, "_to_grid", tr)

    def post_positions_ft(self) -> tuple[NDArray, NDArray]:
        """Local (north_ft, east_ft) of every post, each of shape (rows, cols)."""
        rows, cols = self.grid.shape
        c, r = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
        x, y = self.grid.transform @ (c, r)
        east, north = self._to_grid.transform(x, y, direction="INVERSE")
        return np.asarray(north), np.asarray(east)

    @property
    def has_sea(self) -> bool:
        """The file holds heights below sea level (bathymetry, or land below the sea)."""
        return bool(np.nanmin(self.grid.heights_ft, initial=np.inf) < 0.0)

    def height_ft(self, north_ft: ArrayLike, east_ft: ArrayLike, strict: bool = True) -> NDArray:
        """Height of the ground or the water surface (ft MSL) at local points; arrays broadcast.

        Bilinear on the posts; with ``sea_level_floor`` never below 0 ft. With
        ``strict`` a point outside the coverage or next to a void raises
        :class:`TerrainCoverageError`; otherwise its height is NaN.
        """
        h = self.dem_height_ft(north_ft, east_ft, strict)
        return np.where(h < 0.0, 0.0, h) if self.sea_level_floor else h

    def below_sea_level(self, north_ft: ArrayLike, east_ft: ArrayLike) -> NDArray:
        """Where the file's own height is below 0 ft MSL (NaN outside reads as False)."""
        return self.dem_height_ft(north_ft, east_ft, strict=False) < 0.0

    def dem_height_ft(self, north_ft: ArrayLike, east_ft: ArrayLike, strict: bool = True) -> NDArray:
        """The file's own bilinear height (ft MSL), bathymetry included."""
        north, east = np.broadcast_arrays(np.asarray(north_ft, float), np.asarray(east_ft, float))
        x, y = self._to_grid.transform(east.ravel(), north.ravel())
        col, row = ~self.grid.transform @ (np.asarray(x), np.asarray(y))
        h = bilinear(self.grid.heights_ft, np.asarray(row) - 0.5, np.asarray(col) - 0.5)
        if strict and np.isnan(h).any():
            bad = np.flatnonzero(np.isnan(h))
            first = (float(north.ravel()[bad[0]]), float(east.ravel()[bad[0]]))
            raise TerrainCoverageError(
                f"{len(bad)} point(s) outside the terrain coverage or on a void of "
                f"{Path(self.grid.source).name}; first at north {first[0]:.1f} ft, "
                f"east {first[1]:.1f} ft", len(bad), first)
        return h.reshape(north.shape)


def bilinear(z: NDArray, row: NDArray, col: NDArray) -> NDArray:
    """Bilinear interpolation of ``z`` at fractional (row, col); NaN outside or near voids.

    A point on the last row or column is inside (within 1e-6 of a post, to absorb
    projection round-off); a NaN corner with a non-zero weight gives NaN.
    """
    nr, nc = z.shape
    tol = 1e-6
    inside = (row >= -tol) & (row <= nr - 1 + tol) & (col >= -tol) & (col <= nc - 1 + tol)
    # snap to a post within the tolerance, so a post next to a void keeps its value
    row = np.where(np.abs(row - np.rint(row)) < tol, np.rint(row), row)
    col = np.where(np.abs(col - np.rint(col)) < tol, np.rint(col), col)
    row = np.clip(np.where(inside, row, 0.0), 0, nr - 1)
    col = np.clip(np.where(inside, col, 0.0), 0, nc - 1)
    r0 = np.minimum(np.floor(row).astype(np.intp), max(nr - 2, 0))
    c0 = np.minimum(np.floor(col).astype(np.intp), max(nc - 2, 0))
    fr, fc = row - r0, col - c0
    r1, c1 = np.minimum(r0 + 1, nr - 1), np.minimum(c0 + 1, nc - 1)
    out = np.zeros(row.shape)
    void = ~inside
    for rr, cc, w in ((r0, c0, (1 - fr) * (1 - fc)), (r0, c1, (1 - fr) * fc),
                      (r1, c0, fr * (1 - fc)), (r1, c1, fr * fc)):
        v = z[rr, cc]
        nan = np.isnan(v)
        void |= nan & (w > 0)
        out += w * np.where(nan, 0.0, v)
    out[void] = np.nan
    return out


def load_terrain(source: TerrainSource, frame: LocalFrame) -> FlatTerrain | DemTerrain:
    """The terrain of a mission: its DEM file, or flat ground."""
    if source.path is None:
        return FlatTerrain(source.flat_alt_ft)
    return DemTerrain(read_dem(source.path, source.vertical_units), frame, source.sea_level_floor)
