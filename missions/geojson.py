"""GeoJSON files of buildings and no-fly zones (RFC 7946, WGS84 lon/lat).

A mission names them under ``obstacle_files``; each feature becomes a
polygon building or no-fly zone in the local frame. Building heights follow
the OpenStreetMap conventions: ``height`` (metres unless a unit is written:
``"12"``, ``"12 m"``, ``"40 ft"``, ``"40'"``, ``"12'6\\""``), else
``building:levels`` times a storey height, else a default; each defaulted
height is counted in one note. No-fly zones are polygons, or points with a
``radius`` (metres) property. A feature that is not usable (a line, a
self-intersecting ring, a height in unknown units) is a problem naming the
file and the feature's index and id; all of them are reported at once.

The file is untrusted input: at most :data:`MAX_BYTES` bytes and
:data:`MAX_FEATURES` features, read as plain JSON.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, Problem
from .geodesy import FT_PER_M, LocalFrame
from .inputs import printable, read_text_capped
from .model import Building, NoFlyZone
from .outlines import OutlineError, building_from_outline, make_outline, zone_from_outline

MAX_BYTES = 64_000_000
MAX_FEATURES = 100_000
_FT_UNITS = {"m": FT_PER_M, "metre": FT_PER_M, "metres": FT_PER_M, "meter": FT_PER_M,
             "meters": FT_PER_M, "ft": 1.0, "feet": 1.0, "foot": 1.0, "'": 1.0}
_FEET_INCHES = re.compile(r"^(\d+(?:\.\d+)?)'\s*(\d+(?:\.\d+)?)\"$")
_NUMBER_UNIT = re.compile(r"^([+-]?\d+(?:\.\d+)?)\s*([a-zA-Z']*)$")


@dataclass(frozen=True)
class HeightRules:
    """How a building's height is found when ``height`` is missing."""

    storey_height_ft: float = 10.0
    default_height_ft: float = 30.0


@dataclass
class Obstacles:
    """What one file gave: obstacles, problems (file, feature, field) and notes."""

    buildings: list[Building] = field(default_factory=list)
    zones: list[NoFlyZone] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def read_obstacles(path: Path, kind: str, frame: LocalFrame, rules: HeightRules,
                   where: str) -> Obstacles:
    """Read ``path`` as ``kind`` ("buildings" or "no_fly_zones"); ``where`` names the entry."""
    out = Obstacles()
    data = _load(path, where, out)
    if data is None:
        return out
    features = _features(data)
    if features is None:
        out.problems.append(Problem(where, f"{path.name}: expected a GeoJSON FeatureCollection, "
                                           "Feature or geometry"))
        return out
    if len(features) > MAX_FEATURES:
        out.problems.append(Problem(where, f"{path.name}: {len(features):,} features; at most "
                                           f"{MAX_FEATURES:,}"))
        return out
    defaulted = 0
    names: dict[str, int] = {}
    for i, feat in enumerate(features):
        label = _label(path, i, feat)
        try:
            name = _unique(_name(path, i, feat), names)
            props = _props(feat)
            outline = _outline(feat.get("geometry") if isinstance(feat, Mapping) else None,
                               frame, kind, props)
            if kind == "buildings":
                height_ft, was_default = _height_ft(props, rules)
                defaulted += was_default
                out.buildings.append(building_from_outline(name, outline, height_ft))
            elif isinstance(outline, NoFlyZone):
                out.zones.append(NoFlyZone(name, outline.north_ft, outline.east_ft,
                                           outline.radius_ft))
            else:
                out.zones.append(zone_from_outline(name, outline))
        except (OutlineError, ValueError) as exc:
            out.problems.append(Problem(where, f"{label}: {exc}"))
    if defaulted:
        out.notes.append(f"{path.name}: {defaulted} of {len(out.buildings)} buildings have no "
                         f"height or building:levels; they are {rules.default_height_ft:g} ft tall")
    return out


def _load(path: Path, where: str, out: Obstacles) -> Any:
    if "\0" in str(path):
        out.problems.append(Problem(where, "a file name cannot hold a NUL byte"))
        return None
    if not path.exists():
        out.problems.append(Problem(where, f"GeoJSON file not found (looked for {path})"))
        return None
    try:
        return json.loads(read_text_capped(path, MAX_BYTES, "GeoJSON file"))
    except InputError as exc:
        out.problems.append(Problem(where, str(exc).replace(f"{path}: ", f"{path.name}: ", 1)))
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        out.problems.append(Problem(where, f"{path.name} is not JSON: {printable(str(exc), 200)}"))
    return None



def _features(data: Any) -> list[Any] | None:
    if not isinstance(data, Mapping):
        return None
    if data.get("type") == "FeatureCollection":
        feats = data.get("features")
        return feats if isinstance(feats, list) else None
    if data.get("type") == "Feature":
        return [data]
    if isinstance(data.get("type"), str) and "coordinates" in data:
        return [{"type": "Feature", "geometry": data, "properties": {}}]
    return None


def _props(feat: Any) -> Mapping[str, Any]:
    props = feat.get("properties") if isinstance(feat, Mapping) else None
    return props if isinstance(props, Mapping) else {}


def _label(path: Path, i: int, feat: Any) -> str:
    fid = feat.get("id") if isinstance(feat, Mapping) else None
    return f"{printable(path.name)} feature {i}" + (
        f" (id {printable(str(fid), 80)})" if isinstance(fid, (str, int)) else "")


def _name(path: Path, i: int, feat: Any) -> str:
    if isinstance(feat, Mapping):
        fid = feat.get("id")
        if isinstance(fid, (str, int)) and not isinstance(fid, bool) and str(fid).strip():
            return printable(str(fid), NAME_CHARS)
        for key in ("@id", "osm_id", "name"):
            value = _props(feat).get(key)
            if isinstance(value, (str, int)) and not isinstance(value, bool) and str(value).strip():
                return printable(str(value), NAME_CHARS)
    return printable(f"{path.stem}[{i}]", NAME_CHARS)


NAME_CHARS = 100         # a name longer than this is cut (and marked "...")


def _unique(name: str, seen: dict[str, int]) -> str:
    """``name``, or ``name#k`` with the next k not taken: constant time per name (``seen``
    counts the suffixes tried per base name)."""
    if name not in seen:
        seen[name] = 1
        return name
    k = seen[name]
    while True:
        k += 1
        out = f"{name}#{k}"
        if out not in seen:
            seen[name] = k
            seen[out] = 1
            return out


def _outline(geom: Any, frame: LocalFrame, kind: str, props: Mapping[str, Any]):
    if not isinstance(geom, Mapping) or not isinstance(geom.get("type"), str):
        raise ValueError("no geometry")
    gtype = geom["type"]
    coords = geom.get("coordinates")
    if gtype == "Point" and kind == "no_fly_zones":
        return _circle(coords, frame, props)
    polygons: Any
    if gtype == "Polygon":
        polygons = [coords]
    elif gtype == "MultiPolygon":
        polygons = coords if isinstance(coords, list) else None
    else:
        allowed = "Polygon or MultiPolygon" + (", or a Point with a radius"
                                                if kind == "no_fly_zones" else "")
        raise ValueError(f"a {gtype} is not an obstacle: expected a {allowed}")
    if not isinstance(polygons, list) or not all(isinstance(p, list) for p in polygons):
        raise ValueError(f"{gtype} coordinates are not lists of rings")
    return make_outline([[_local_ring(r, frame) for r in rings] for rings in polygons])


def _local_ring(ring: Any, frame: LocalFrame) -> list[tuple[float, float]]:
    lonlat = _positions(ring)
    north, east = frame.to_local(lonlat[:, 1], lonlat[:, 0])
    return list(zip(north.tolist(), east.tolist()))


def _positions(ring: Any) -> np.ndarray:
    if not isinstance(ring, list) or not all(isinstance(p, list) and len(p) >= 2 for p in ring):
        raise ValueError("a ring is not a list of [lon, lat] positions")
    try:
        lonlat = np.array([[float(p[0]), float(p[1])] for p in ring])
    except (TypeError, ValueError, OverflowError):
        raise ValueError("a position is not a pair of numbers") from None
    if not np.isfinite(lonlat).all() or (np.abs(lonlat[:, 0]) > 180).any() \
            or (np.abs(lonlat[:, 1]) > 90).any():
        raise ValueError("a position is outside longitude -180..180, latitude -90..90 "
                         "(GeoJSON is [lon, lat] in WGS84)")
    return lonlat


def _circle(coords: Any, frame: LocalFrame, props: Mapping[str, Any]) -> NoFlyZone:
    lonlat = _positions([coords])[0]
    radius = props.get("radius")
    if isinstance(radius, bool) or not isinstance(radius, (int, float)) \
            or not 0 < radius <= 30_000:
        raise ValueError("a Point zone needs a radius property in metres (0 < radius <= 30000)")
    north, east = frame.to_local(lonlat[1], lonlat[0])
    return NoFlyZone("", float(north), float(east), float(radius) * FT_PER_M)


def _height_ft(props: Mapping[str, Any], rules: HeightRules) -> tuple[float, bool]:
    """(height in ft, whether the default was used)."""
    if props.get("height") is not None:
        h = parse_length_ft(props["height"], "height")
    elif props.get("building:levels") is not None:
        levels = parse_length_ft(props["building:levels"], "building:levels", unitless=True)
        h = levels * rules.storey_height_ft
    else:
        return rules.default_height_ft, True
    if not 0 < h <= 100_000:
        raise ValueError(f"height {h:g} ft is not within 0 < height <= 100000 ft")
    return h, False


def parse_length_ft(value: Any, key: str, unitless: bool = False) -> float:
    """An OSM length (metres by default) in feet; ``unitless`` for counts like levels."""
    if isinstance(value, bool):
        raise ValueError(f"{key} = {value!r} is not a number")
    if isinstance(value, (int, float)):
        if isinstance(value, int) and abs(value) > 10**9 or not math.isfinite(value):
            raise ValueError(f"{key} = {value!r} is not a finite number of a sensible size")
        return float(value) * (1.0 if unitless else FT_PER_M)
    text = str(value).strip().replace(",", ".")
    m = _FEET_INCHES.match(text)
    if m and not unitless:
        return float(m.group(1)) + float(m.group(2)) / 12.0
    m = _NUMBER_UNIT.match(text)
    if not m:
        raise ValueError(f"{key} = {value!r} is not a number")
    number, unit = float(m.group(1)), m.group(2).lower()
    if unitless:
        if unit:
            raise ValueError(f"{key} = {value!r}: expected a number of levels")
        return number
    if unit and unit not in _FT_UNITS:
        raise ValueError(f"{key} = {value!r}: unknown units {unit!r} (expected m or ft)")
    return number * _FT_UNITS.get(unit, FT_PER_M)
