"""A flown run in other tools' formats: QGroundControl plan, GeoJSON, KML, CSV.

Every export is text made from a :class:`~ctgplan.reports.analysis.run_data.RunView`
(the log's truth track, arrivals and the mission rebuilt from its attachments);
writing the file is the caller's job. Positions go back to WGS84 through the
mission's local frame; altitudes are MSL unless a format or option says
otherwise. What each format holds:

- ``csv``: one row per truth sample: time, latitude, longitude, altitude MSL
  and AGL (ft), velocity (ft/s), phase and the waypoint being flown to.
- ``geojson``: the track as a LineString (``[lon, lat, alt m MSL]``), the
  waypoints as Points, buildings (with heights) and no-fly zones as Polygons.
- ``kml``: the track as a 3-D LineString (absolute altitudes), buildings as
  extruded polygons at their roof altitude, zones as tall extruded polygons,
  waypoints as placemarks, for Google Earth.
- ``plan``: a QGroundControl plan: take-off, the route (the flown track reduced
  by shapely's ``simplify`` within ``tolerance_ft`` between waypoints, each
  mission waypoint kept at its own position, hover waypoints with a hold time),
  landing, and the no-fly zones, buildings and operating area as geofence
  exclusion/inclusion polygons and circles.
"""

from __future__ import annotations

import csv
import io
import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

import numpy as np
import shapely

from ...missions.errors import InputError
from ...missions.geodesy import M_PER_FT
from ...missions.inputs import printable
from ...missions.outlines import outline_geometry
from ...terrain.obstacles import building_footprint, zone_footprint
from ..analysis.run_data import RunView
from .features import Flown, mission_features, obstacles_as_flown
from .features import lonlat as _lonlat
from .features import rings_lonlat as _rings_lonlat

FORMATS = ("plan", "geojson", "kml", "csv")
ALT_FRAMES = {"msl": 0, "relative": 3, "terrain": 10}
HOLD_S = 2.0          # hold time written for hover waypoints (an import reads > 0 as hover)


def _need_world(v: RunView):
    if v.world is None:
        raise InputError(f"{v.data.path}: cannot export: {v.world_error or 'no mission in the log'}")
    return v.world


def waypoint_per_sample(v: RunView) -> list[str]:
    """The waypoint being flown to at each truth sample (from the arrivals in the log)."""
    arrivals = [(float(a["t_s"]), a["waypoint"]) for a in v.summary.get("arrivals", [])]
    names = [w.name for w in v.mission.waypoints] if v.mission else []
    out = []
    k = 0
    for t in v.t:
        while k < len(arrivals) and t > arrivals[k][0]:
            k += 1
        if k < len(arrivals):
            out.append(arrivals[k][1])
        else:
            out.append(arrivals[-1][1] if arrivals else (names[0] if names else ""))
    return out


def to_csv(v: RunView) -> str:
    w = _need_world(v)
    lat, lon = w.mission.frame.to_geodetic(v.x[:, 0], v.x[:, 1])
    ground = w.terrain.height_ft(v.x[:, 0], v.x[:, 1], strict=False)
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(["t_s", "lat_deg", "lon_deg", "alt_msl_ft", "alt_agl_ft", "v_north_fps",
                  "v_east_fps", "v_up_fps", "phase", "waypoint"])
    for i, wp in enumerate(waypoint_per_sample(v)):
        s = v.x[i]
        out.writerow([f"{v.t[i]:.3f}", f"{lat[i]:.8f}", f"{lon[i]:.8f}", f"{s[2]:.3f}",
                      "" if not np.isfinite(ground[i]) else f"{s[2] - ground[i]:.3f}",
                      f"{s[3]:.4f}", f"{s[4]:.4f}", f"{s[5]:.4f}", v.phase[i], wp])
    return buf.getvalue()


def _flown(v: RunView) -> list[Flown]:
    """The obstacles of the world as flown (events up to the track's end), with their times."""
    return obstacles_as_flown(_need_world(v), float(v.t[-1]) if len(v.t) else 0.0)


def to_geojson(v: RunView) -> str:
    w = _need_world(v)
    m = w.mission
    coords = [[*ll, round(float(z) * M_PER_FT, 3)] for ll, z in zip(_lonlat(m, v.x[:, :2]), v.x[:, 2])]
    track = {"type": "Feature", "id": "track",
             "geometry": {"type": "LineString", "coordinates": coords},
             "properties": {"kind": "track", "mission": v.name, "altitude": "m MSL",
                            "t_start_s": float(v.t[0]) if len(v.t) else 0.0,
                            "t_end_s": float(v.t[-1]) if len(v.t) else 0.0}}
    feats = [track, *mission_features(w, _flown(v))]
    return json.dumps({"type": "FeatureCollection", "features": feats}, indent=1) + "\n"


KML = "http://www.opengis.net/kml/2.2"
GX = "http://www.google.com/kml/ext/2.2"
# KML colours are aabbggrr
KML_STYLES = {"track": ("ff00a5ff", 3.0, None), "building": ("ff808080", 1.0, "99b4b4b4"),
              "no_fly_zone": ("ff0000ff", 1.5, "550000ff"), "waypoint": ("ff00ffff", 1.0, None)}


def _when(v: RunView, t_s: float) -> str:
    """A simulated time as the log's UTC instant (ISO 8601, ms)."""
    ns = v.data.anchor_ns + int(round(t_s * 1e9))
    return datetime.fromtimestamp(ns / 1e9, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def to_kml(v: RunView) -> str:
    """The track (a line, and a gx:Track with a time per sample for Google Earth's time
    slider), the obstacles as flown (extruded, styled, with the TimeSpan they existed
    in) and the waypoints."""
    w = _need_world(v)
    m = w.mission
    ET.register_namespace("", KML)
    ET.register_namespace("gx", GX)
    root = ET.Element(f"{{{KML}}}kml")
    doc = ET.SubElement(root, f"{{{KML}}}Document")
    ET.SubElement(doc, f"{{{KML}}}name").text = f"ctgplan: {v.name}"
    for sid, (line_color, width, fill) in KML_STYLES.items():
        st = ET.SubElement(doc, f"{{{KML}}}Style", id=sid)
        ls = ET.SubElement(st, f"{{{KML}}}LineStyle")
        ET.SubElement(ls, f"{{{KML}}}color").text = line_color
        ET.SubElement(ls, f"{{{KML}}}width").text = f"{width:g}"
        ps = ET.SubElement(st, f"{{{KML}}}PolyStyle")
        ET.SubElement(ps, f"{{{KML}}}color").text = fill or "00000000"
        ET.SubElement(ps, f"{{{KML}}}fill").text = "1" if fill else "0"

    def placemark(name: str, style: str) -> ET.Element:
        pm = ET.SubElement(doc, f"{{{KML}}}Placemark")
        ET.SubElement(pm, f"{{{KML}}}name").text = name
        ET.SubElement(pm, f"{{{KML}}}styleUrl").text = f"#{style}"
        return pm

    def coords(lonlat: Sequence[Sequence[float]], alts_m: Sequence[float]) -> str:
        return " ".join(f"{a:.8f},{b:.8f},{z:.2f}" for (a, b), z in zip(lonlat, alts_m))

    ll = _lonlat(m, v.x[:, :2])
    alts = (v.x[:, 2] * M_PER_FT).tolist()
    line = ET.SubElement(placemark("track", "track"), f"{{{KML}}}LineString")
    ET.SubElement(line, f"{{{KML}}}altitudeMode").text = "absolute"
    ET.SubElement(line, f"{{{KML}}}coordinates").text = coords(ll, alts)
    timed = ET.SubElement(placemark("track (timed)", "track"), f"{{{GX}}}Track")
    ET.SubElement(timed, f"{{{KML}}}altitudeMode").text = "absolute"
    for t in v.t:
        ET.SubElement(timed, f"{{{KML}}}when").text = _when(v, float(t))
    for (a, b), z in zip(ll, alts):
        ET.SubElement(timed, f"{{{GX}}}coord").text = f"{a:.8f} {b:.8f} {z:.2f}"
    zmax = float(np.max(v.x[:, 2])) + 300.0 if len(v.x) else 1000.0
    for o in _flown(v):
        roof_m = (o.top_ft if o.top_ft is not None else zmax) * M_PER_FT
        pm = placemark(f"{o.kind} {o.name}", o.kind)
        if o.from_s > 0 or o.until_s is not None:
            span = ET.SubElement(pm, f"{{{KML}}}TimeSpan")
            ET.SubElement(span, f"{{{KML}}}begin").text = _when(v, o.from_s)
            if o.until_s is not None:
                ET.SubElement(span, f"{{{KML}}}end").text = _when(v, o.until_s)
        multi = ET.SubElement(pm, f"{{{KML}}}MultiGeometry")
        for rings in _rings_lonlat(m, o.footprint):
            poly = ET.SubElement(multi, f"{{{KML}}}Polygon")
            ET.SubElement(poly, f"{{{KML}}}extrude").text = "1"
            ET.SubElement(poly, f"{{{KML}}}altitudeMode").text = "absolute"
            for k, ring in enumerate(rings):
                bound = ET.SubElement(poly, f"{{{KML}}}{'outerBoundaryIs' if k == 0 else 'innerBoundaryIs'}")
                lr = ET.SubElement(ET.SubElement(bound, f"{{{KML}}}LinearRing"), f"{{{KML}}}coordinates")
                lr.text = coords(ring, [roof_m] * len(ring))
    for wp in m.waypoints:
        p = w.position_ft(wp)
        pt = ET.SubElement(placemark(f"waypoint {wp.name}", "waypoint"), f"{{{KML}}}Point")
        ET.SubElement(pt, f"{{{KML}}}altitudeMode").text = "absolute"
        wll = _lonlat(m, np.array([[wp.north_ft, wp.east_ft]]))
        ET.SubElement(pt, f"{{{KML}}}coordinates").text = coords(wll, [float(p[2]) * M_PER_FT])
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def route_points(v: RunView, tolerance_ft: float) -> list[tuple[np.ndarray, str | None]]:
    """(north, east, alt MSL) vertices of the simplified route and the waypoint each ends
    (None for a vertex between waypoints). Each mission waypoint keeps its position."""
    w = _need_world(v)
    arrivals = [(float(a["t_s"]), a["waypoint"]) for a in v.summary.get("arrivals", [])]
    known = {wp.name: wp for wp in w.mission.waypoints}
    out: list[tuple[np.ndarray, str | None]] = []
    t0 = v.t[0] if len(v.t) else 0.0
    for t1, name in arrivals:
        sel = (v.t >= t0) & (v.t <= t1)
        seg = v.x[sel, :3]
        end = w.position_ft(known[name]) if name in known else (seg[-1] if len(seg) else None)
        if len(seg) >= 2:
            # simplified between the route's ends (the last waypoint, or the track's start,
            # and this waypoint), so that every sample of the leg stays within the
            # tolerance of the route flown through the waypoints themselves
            ends = [out[-1][0] if out else seg[0], *([] if end is None else [end])]
            line = shapely.LineString(np.vstack([ends[0], seg, *ends[1:]]))   # simplify keeps z
            kept = np.asarray(shapely.get_coordinates(shapely.simplify(line, tolerance_ft),
                                                      include_z=True))
            out += [(p, None) for p in kept[1:-1]]
        if end is not None:
            out.append((np.asarray(end, float), name))
        t0 = t1
    return out


def to_plan(v: RunView, tolerance_ft: float = 10.0, alt_frame: str = "relative") -> str:
    if alt_frame not in ALT_FRAMES:
        raise InputError(f"altitude frame {alt_frame!r}: expected one of {', '.join(ALT_FRAMES)}")
    w = _need_world(v)
    m = w.mission
    frame = ALT_FRAMES[alt_frame]
    home_ground = float(w.terrain.height_ft(m.start.north_ft, m.start.east_ft, strict=False))
    home_ll = _lonlat(m, np.array([[m.start.north_ft, m.start.east_ft]]))[0]
    kinds = {wp.name: wp.type for wp in m.waypoints}

    def alt_m(p: np.ndarray) -> float:
        if frame == 0:
            z = p[2]
        elif frame == 3:
            z = p[2] - home_ground
        else:
            z = p[2] - float(w.terrain.height_ft(p[0], p[1], strict=False))
        return round(float(z) * M_PER_FT, 3)

    items: list[dict[str, Any]] = []

    names: dict[str, str] = {}            # doJumpId -> waypoint name, read back by import-plan

    def item(cmd: int, p: np.ndarray | None, hold: float = 0.0) -> None:
        if p is None:
            lat_lon: list[float | None] = [None, None]
            alt: float = 0.0
        else:
            lat_lon = list(_lonlat(m, np.asarray(p[:2], float)[None])[0][::-1])
            alt = alt_m(p)
        items.append({"AMSLAltAboveTerrain": None, "Altitude": alt, "AltitudeMode": 1,
                      "autoContinue": True, "command": cmd, "doJumpId": len(items) + 1,
                      "frame": frame, "params": [hold, 0, 0, None, *lat_lon, alt],
                      "type": "SimpleItem"})

    route = route_points(v, tolerance_ft)
    if m.takeoff.value != "none":
        first = route[0][0] if route else np.array([m.start.north_ft, m.start.east_ft, home_ground])
        item(22, np.array([m.start.north_ft, m.start.east_ft, first[2]]))
    for p, name in route:
        hover = name is not None and kinds.get(name) is not None and kinds[name].hover
        item(16, p, HOLD_S if hover else 0.0)
        if name is not None and name in kinds:
            names[str(len(items))] = name
    if m.landing.value != "none" and route:
        last = route[-1][0]
        item(21, np.array([last[0], last[1], float(w.terrain.height_ft(last[0], last[1],
                                                                      strict=False))]))
    fence: dict[str, Any] = {"circles": [], "polygons": [], "version": 2}
    notes = _fences(fence, v)
    plan = {"fileType": "Plan", "groundStation": "ctgplan", "version": 1, "geoFence": fence,
            "ctgplan": {"names": names, **({"notes": notes} if notes else {})},
            "mission": {"cruiseSpeed": 15, "firmwareType": 12, "globalPlanAltitudeMode": 1,
                        "hoverSpeed": 5, "items": items, "vehicleType": 2, "version": 2,
                        "plannedHomePosition": [home_ll[1], home_ll[0],
                                                round(home_ground * M_PER_FT, 3)]},
            "rallyPoints": {"points": [], "version": 2}}
    return json.dumps(plan, indent=4) + "\n"


def _fences(fence: dict[str, Any], v: RunView) -> list[str]:
    """Circles stay circles; polygons (zones, building footprints) become exclusion
    polygons of their outer rings (a plan cannot say a hole); the operating area inclusion.
    Obstacles events added are fenced too (a fence has no time): the notes say when each
    came and went."""
    m = _need_world(v).mission

    def polygons(geom, inclusion: bool) -> None:
        for rings in _rings_lonlat(m, geom):
            fence["polygons"].append({"inclusion": inclusion, "version": 1,
                                      "polygon": [[b, a] for a, b in rings[0][:-1]]})

    for z in m.no_fly_zones:
        if z.outline is not None:
            polygons(zone_footprint(z), False)
            continue
        ll = _lonlat(m, np.array([[z.north_ft, z.east_ft]]))[0]
        fence["circles"].append({"circle": {"center": [ll[1], ll[0]],
                                            "radius": round(z.radius_ft * M_PER_FT, 3)},
                                 "inclusion": False, "version": 1})
    for b in m.buildings:
        polygons(building_footprint(b), False)
    if m.operating_area is not None:
        polygons(outline_geometry(m.operating_area), True)
    notes = []
    for o in _flown(v):
        if o.from_s > 0:
            polygons(o.footprint, False)
        if o.from_s > 0 or o.until_s is not None:
            notes.append(f"{o.kind} {printable(o.name)}: from t = {o.from_s:g} s"
                         + (f" until t = {o.until_s:g} s" if o.until_s is not None else "")
                         + " (events of the mission)")
    return notes


def export_text(v: RunView, fmt: str, tolerance_ft: float = 10.0, alt_frame: str = "relative") -> str:
    if fmt == "csv":
        return to_csv(v)
    if fmt == "geojson":
        return to_geojson(v)
    if fmt == "kml":
        return to_kml(v)
    if fmt == "plan":
        return to_plan(v, tolerance_ft, alt_frame)
    raise InputError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")


