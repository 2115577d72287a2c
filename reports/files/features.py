"""A mission's world as GeoJSON features (RFC 7946: [lon, lat], altitudes in metres MSL).

Shared by ``ctgplan export --format geojson`` (with the flown track) and the log's
``/geojson`` topic (foxglove.GeoJSON, for the Map panel, re-sent after each
event). Buildings carry their height and roof, zones their name, and an
``operating_area`` is one polygon of its own (the planner blocks its outside).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...missions.geodesy import M_PER_FT
from ...missions.model import Mission
from ...missions.outlines import outline_geometry
from ...terrain.obstacles import building_footprint, zone_footprint
from ...terrain.world import World

Feature = dict[str, Any]


def lonlat(m: Mission, north_east: np.ndarray) -> list[list[float]]:
    lat, lon = m.frame.to_geodetic(north_east[:, 0], north_east[:, 1])
    return [[round(float(a), 8), round(float(b), 8)]
            for b, a in zip(np.atleast_1d(lat), np.atleast_1d(lon))]


def rings_lonlat(m: Mission, geom) -> list[list[list[list[float]]]]:
    """Every polygon of ``geom`` as GeoJSON rings of [lon, lat], closed, exterior first."""
    polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
    return [[lonlat(m, np.asarray(r.coords)) for r in (p.exterior, *p.interiors)] for p in polys]


def obstacles(world: World) -> list[tuple[str, str, Any, float | None, float | None]]:
    """(kind, name, footprint, base ft MSL, top ft MSL) of every building and zone."""
    m, env = world.mission, world.env
    out: list[tuple[str, str, Any, float | None, float | None]] = []
    for b, top in zip(m.buildings, env.tops_ft):
        out.append(("building", b.name, building_footprint(b), float(top - b.height_ft), float(top)))
    out += [("no_fly_zone", z.name, zone_footprint(z), None, None) for z in m.no_fly_zones]
    return out


def _polygon(rings: list) -> dict[str, Any]:
    return ({"type": "Polygon", "coordinates": rings[0]} if len(rings) == 1
            else {"type": "MultiPolygon", "coordinates": rings})


def mission_features(world: World) -> list[Feature]:
    """Waypoints (points at their altitude), buildings and no-fly zones (polygons)."""
    m = world.mission
    feats: list[Feature] = []
    for wp in m.waypoints:
        try:
            alt = float(world.position_ft(wp)[2])
        except Exception:          # off the terrain: validate says so; the point keeps its 2-D place
            alt = float(wp.alt_ft)
        ll = lonlat(m, np.array([[wp.north_ft, wp.east_ft]]))[0]
        feats.append({"type": "Feature", "id": f"waypoint/{wp.name}",
                      "geometry": {"type": "Point", "coordinates": [*ll, round(alt * M_PER_FT, 3)]},
                      "properties": {"kind": "waypoint", "name": wp.name, "type": int(wp.type),
                                     "alt_ft": wp.alt_ft, "alt_ref": str(wp.alt_ref)}})
    for kind, name, fp, base, top in obstacles(world):
        props: dict[str, Any] = {"kind": kind, "name": name}
        if kind == "building":
            assert base is not None and top is not None
            props |= {"height": round((top - base) * M_PER_FT, 3), "height_ft": round(top - base, 3),
                      "roof_ft_msl": round(top, 3)}
        feats.append({"type": "Feature", "id": f"{kind}/{name}", "geometry": _polygon(rings_lonlat(m, fp)),
                      "properties": props})
    if m.operating_area is not None:
        feats.append({"type": "Feature", "id": "operating_area",
                      "geometry": _polygon(rings_lonlat(m, outline_geometry(m.operating_area))),
                      "properties": {"kind": "operating_area", "name": "operating area"}})
    return feats
