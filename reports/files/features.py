"""A mission's world as GeoJSON features (RFC 7946: [lon, lat], altitudes in metres MSL).

Shared by ``ctgplan export --format geojson`` (with the flown track) and the log's
``/geojson`` topic (foxglove.GeoJSON, for the Map panel, re-sent after each
event). Buildings carry their height and roof, zones their name, and an
``operating_area`` is one polygon of its own (the planner blocks its outside).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...missions.geodesy import M_PER_FT
from ...missions.model import Mission
from ...missions.outlines import outline_geometry
from ...planner.events import world_at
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


@dataclass(frozen=True)
class Flown:
    """An obstacle of the world as flown: (kind, name, footprint, base, top) and when it
    was there, from ``from_s`` (0: from the start) until ``until_s`` (None: to the end)."""

    kind: str
    name: str
    footprint: Any
    base_ft: float | None
    top_ft: float | None
    from_s: float = 0.0
    until_s: float | None = None


def obstacles_as_flown(world: World, end_s: float | None = None) -> list[Flown]:
    """Every obstacle the flight met: the starting world's and those events added (an
    obstacle an event removed or changed ends at the event), events up to ``end_s``."""
    times = sorted({0.0, *(e.at_s for e in world.mission.events
                           if end_s is None or e.at_s <= end_s + 1e-9)})
    open_: dict[tuple, Flown] = {}
    done: list[Flown] = []
    for t in times:
        now = {(k, n, fp.wkb, top): (k, n, fp, base, top)
               for k, n, fp, base, top in obstacles(world_at(world, t))}
        for key in [k for k in open_ if k not in now]:
            done.append(replace(open_.pop(key), until_s=t))
        for key, (k, n, fp, base, top) in now.items():
            if key not in open_:
                open_[key] = Flown(k, n, fp, base, top, t)
    return done + list(open_.values())


def _polygon(rings: list) -> dict[str, Any]:
    return ({"type": "Polygon", "coordinates": rings[0]} if len(rings) == 1
            else {"type": "MultiPolygon", "coordinates": rings})


def mission_features(world: World, flown: list[Flown] | None = None) -> list[Feature]:
    """Waypoints (points at their altitude), buildings and no-fly zones (polygons): the
    world's, or ``flown`` (:func:`obstacles_as_flown`: each with ``from_s`` and, if it
    ended, ``until_s``)."""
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
    items = flown if flown is not None else [Flown(*o) for o in obstacles(world)]
    ids: dict[str, int] = {}
    for o in items:
        props: dict[str, Any] = {"kind": o.kind, "name": o.name}
        if o.kind == "building":
            assert o.base_ft is not None and o.top_ft is not None
            props |= {"height": round((o.top_ft - o.base_ft) * M_PER_FT, 3),
                      "height_ft": round(o.top_ft - o.base_ft, 3), "roof_ft_msl": round(o.top_ft, 3)}
        if flown is not None:
            props["from_s"] = o.from_s
            if o.until_s is not None:
                props["until_s"] = o.until_s
        fid = f"{o.kind}/{o.name}"
        ids[fid] = ids.get(fid, 0) + 1                 # an obstacle changed by an event: two
        feats.append({"type": "Feature", "id": fid if ids[fid] == 1 else f"{fid}#{ids[fid]}",
                      "geometry": _polygon(rings_lonlat(m, o.footprint)), "properties": props})
    if m.operating_area is not None:
        feats.append({"type": "Feature", "id": "operating_area",
                      "geometry": _polygon(rings_lonlat(m, outline_geometry(m.operating_area))),
                      "properties": {"kind": "operating_area", "name": "operating area"}})
    return feats
