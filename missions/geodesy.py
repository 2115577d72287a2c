"""Latitude/longitude <-> local feet.

The local frame is a tangent plane centred on the mission origin: an azimuthal
equidistant projection (``+proj=aeqd``) on WGS84 in international feet, with
x = north and y = east. Altitude is feet above mean sea level and is not
touched here: a 3-D topocentric frame would tilt its "up" axis by about 100 ft
over 20 km and corrupt terrain clearance (DESIGN.md, Frames and units).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Transformer

FT_PER_M = 1.0 / 0.3048
M_PER_FT = 0.3048


@dataclass(frozen=True)
class LocalFrame:
    """The mission's local horizontal frame, anchored at ``origin``.

    ``georeferenced`` is False for purely synthetic missions written in local
    feet with no origin; their frame is anchored at 0 N, 0 E so that the maths
    is the same, but exported rasters say the position is not real.
    """

    lat_deg: float
    lon_deg: float
    georeferenced: bool = True
    _fwd: Transformer = field(init=False, repr=False, compare=False)
    _inv: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = self.crs
        object.__setattr__(self, "_fwd", Transformer.from_crs("EPSG:4326", crs, always_xy=True))
        object.__setattr__(self, "_inv", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))

    @property
    def proj4(self) -> str:
        return (
            f"+proj=aeqd +lat_0={self.lat_deg!r} +lon_0={self.lon_deg!r} "
            "+x_0=0 +y_0=0 +ellps=WGS84 +units=ft +no_defs"
        )

    @property
    def crs(self) -> CRS:
        return CRS.from_proj4(self.proj4)

    def to_local(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> tuple[NDArray, NDArray]:
        """(lat, lon) in degrees -> (north_ft, east_ft); arrays broadcast."""
        east, north = self._fwd.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
        return np.asarray(north, float), np.asarray(east, float)

    def to_geodetic(self, north_ft: ArrayLike, east_ft: ArrayLike) -> tuple[NDArray, NDArray]:
        """(north_ft, east_ft) -> (lat, lon) in degrees; arrays broadcast."""
        lon, lat = self._inv.transform(np.asarray(east_ft, float), np.asarray(north_ft, float))
        return np.asarray(lat, float), np.asarray(lon, float)
