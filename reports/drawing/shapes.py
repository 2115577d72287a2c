"""Footprints on matplotlib axes: polygons with holes and several parts, in (east, north).

Shared by the report's and the CTG map's figures. Footprints are shapely
geometries with x = north, y = east (the local frame); the axes are drawn
east to the right, north up.
"""

from __future__ import annotations

import numpy as np
import shapely
from matplotlib.patches import PathPatch
from matplotlib.path import Path

MAX_LABELS = 40      # more obstacles than this: no name labels (a city would be unreadable)


def parts(geom) -> list[shapely.Polygon]:
    """The polygons of a Polygon or MultiPolygon (empty parts dropped)."""
    polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
    return [p for p in polys if isinstance(p, shapely.Polygon) and not p.is_empty]


def rings(geom) -> list[np.ndarray]:
    """Every ring (exteriors and holes) of ``geom`` as (K, 2) arrays of (north, east)."""
    out = []
    for p in parts(geom):
        out.append(np.asarray(p.exterior.coords))
        out += [np.asarray(r.coords) for r in p.interiors]
    return out


def footprint_path(geom) -> Path:
    """The path of ``geom``, holes left open (even-odd), in (east, north) axes."""
    verts, codes = [], []
    for ring in rings(geom):
        xy = ring[:, ::-1]
        verts.append(np.vstack([xy, xy[:1]]))
        codes += [Path.MOVETO] + [Path.LINETO] * (len(xy) - 1) + [Path.CLOSEPOLY]
    return Path(np.vstack(verts) if verts else np.zeros((0, 2)), codes or None)


def footprint_patch(geom, **kw) -> PathPatch:
    """One patch for ``geom`` (:func:`footprint_path`)."""
    return PathPatch(footprint_path(geom), **kw)


def label_point(geom) -> tuple[float, float]:
    """(east, north) of a point inside ``geom``, for its label."""
    p = geom.point_on_surface()
    return float(p.y), float(p.x)
