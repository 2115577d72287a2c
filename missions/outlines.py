"""Polygon footprints: rings in the local frame -> a checked :data:`Outline`.

A polygon building or no-fly zone comes from a mission file (``outline:``
rings of north/east feet or lat/lon) or from GeoJSON. Either way it arrives
here as lists of rings, is checked (at least three distinct corners, no
self-intersection, holes inside their shell, a size a mission can hold) and
becomes an :data:`~ctgplan.missions.model.Outline` plus the derived point
inside it, its minimum rotated rectangle and the circle around it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely

from .model import OUTSIDE_AREA, Building, NoFlyZone, Outline

MAX_VERTICES = 20_000        # per outline: a footprint, not a survey
MAX_SIZE_FT = 100_000.0      # as the rectangles' sides (docs/guide/mission-files.md, "Bounds and limits")

Rings = Sequence[Sequence[Sequence[float]]]      # [exterior, hole, ...] of (north, east) pairs


class OutlineError(ValueError):
    """An outline that is not a usable polygon; the message says why."""


def outline_geometry(outline: Outline) -> shapely.Polygon | shapely.MultiPolygon:
    """The shapely geometry (x = north, y = east) of ``outline``."""
    polys = [shapely.Polygon(rings[0], rings[1:]) for rings in outline]
    return polys[0] if len(polys) == 1 else shapely.MultiPolygon(polys)


def make_outline(polygons: Sequence[Rings]) -> Outline:
    """Check ``polygons`` (each ``[exterior, holes...]``) and return them as an Outline.

    Raises :class:`OutlineError` naming the first thing wrong.
    """
    if not polygons:
        raise OutlineError("an outline needs at least one polygon")
    out = []
    count = 0
    for k, rings in enumerate(polygons):
        part = f"polygon {k + 1}: " if len(polygons) > 1 else ""
        clean = [_ring(r, part + ("exterior ring" if i == 0 else f"hole {i}"))
                 for i, r in enumerate(rings)]
        if not clean:
            raise OutlineError(part + "a polygon needs an exterior ring")
        count += sum(len(r) for r in clean)
        out.append(tuple(clean))
    if count > MAX_VERTICES:
        raise OutlineError(f"{count:,} corners; an outline has at most {MAX_VERTICES:,}")
    outline = tuple(out)
    geom = outline_geometry(outline)
    if not shapely.is_valid(geom):
        raise OutlineError("not a valid polygon: " + _reason(geom))
    if geom.area <= 0.0:
        raise OutlineError("the outline encloses no area")
    n0, e0, n1, e1 = geom.bounds
    if max(n1 - n0, e1 - e0) > MAX_SIZE_FT:
        raise OutlineError(f"the outline is {max(n1 - n0, e1 - e0):,.0f} ft across; "
                           f"an obstacle is at most {MAX_SIZE_FT:,.0f} ft")
    return outline


def _ring(ring: Sequence[Sequence[float]], what: str) -> tuple[tuple[float, float], ...]:
    pts = [(float(p[0]), float(p[1])) for p in ring]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]                               # GeoJSON closes its rings
    if not all(math.isfinite(c) for p in pts for c in p):
        raise OutlineError(f"{what}: a corner is not a finite number")
    if len(set(pts)) < 3:
        raise OutlineError(f"{what}: needs at least 3 distinct corners, got {len(set(pts))}")
    return tuple(pts)


def _reason(geom) -> str:
    """shapely's reason, with the place in feet: 'Self-intersection at north 10 ft, east 5 ft'."""
    text = shapely.is_valid_reason(geom)
    head, _, rest = text.partition("[")
    try:
        n, e = (float(v) for v in rest.rstrip("]").split()[:2])
    except ValueError:
        return text.lower()
    return f"{head.strip().lower()} at north {n:.1f} ft, east {e:.1f} ft"


def circle_outline(north_ft: float, east_ft: float, radius_ft: float, sides: int = 64) -> Outline:
    """A circle as the polygon inscribed in it (``sides`` corners)."""
    a = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = tuple((float(north_ft + radius_ft * np.cos(t)), float(east_ft + radius_ft * np.sin(t)))
                 for t in a)
    return (ring,),


def union_outline(outlines: Sequence[Outline]) -> Outline:
    """The union of several outlines, as one Outline."""
    geom = shapely.union_all([outline_geometry(o) for o in outlines])
    return geometry_outline(geom)


def geometry_outline(geom) -> Outline:
    """A shapely Polygon or MultiPolygon (x = north, y = east) as an Outline."""
    polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
    return tuple(tuple(tuple((float(x), float(y)) for x, y in np.asarray(r.coords)[:-1])
                       for r in (p.exterior, *p.interiors))
                 for p in polys if isinstance(p, shapely.Polygon) and not p.is_empty)


def outside_zone(area: Outline, margin_ft: float = 2_000_000.0) -> NoFlyZone:
    """The no-fly zone that is everything outside ``area``: a wide square with the area as
    its holes (each part of the area a hole), so every obstacle query sees it."""
    geom = outline_geometry(area)
    n0, e0, n1, e1 = geom.bounds
    box = shapely.box(n0 - margin_ft, e0 - margin_ft, n1 + margin_ft, e1 + margin_ft)
    outline = geometry_outline(shapely.difference(box, geom))
    cn, ce = (n0 + n1) / 2, (e0 + e1) / 2
    return NoFlyZone(OUTSIDE_AREA, float(n0 - margin_ft / 2), float(ce),
                     float(np.hypot(n1 - cn, e1 - ce) + 2 * margin_ft), outline)


def building_from_outline(name: str, outline: Outline, height_ft: float) -> Building:
    """A polygon building: its point inside, and the minimum rotated rectangle as its box."""
    geom = outline_geometry(outline)
    inside = geom.point_on_surface()
    length, width, heading = _box(geom)
    return Building(name, float(inside.x), float(inside.y), length, width, float(height_ft),
                    heading, outline)


def zone_from_outline(name: str, outline: Outline) -> NoFlyZone:
    """A polygon no-fly zone: its point inside and the radius holding all of it."""
    geom = outline_geometry(outline)
    inside = geom.point_on_surface()
    xy = shapely.get_coordinates(geom)
    radius = float(np.max(np.hypot(xy[:, 0] - inside.x, xy[:, 1] - inside.y)))
    return NoFlyZone(name, float(inside.x), float(inside.y), radius, outline)


def _box(geom) -> tuple[float, float, float]:
    """(length_ft, width_ft, heading_deg) of the minimum rotated rectangle of ``geom``."""
    rect = shapely.minimum_rotated_rectangle(geom)
    xy = np.asarray(rect.exterior.coords)[:4]
    sides = np.diff(np.vstack([xy, xy[:1]]), axis=0)[:2]
    lengths = np.hypot(sides[:, 0], sides[:, 1])
    k = int(np.argmax(lengths))
    heading = math.degrees(math.atan2(sides[k, 1], sides[k, 0])) % 180.0   # clockwise from north
    return float(max(lengths[k], 1e-6)), float(max(lengths[1 - k], 1e-6)), heading
