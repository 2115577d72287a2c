"""OpenStreetMap extracts -> a GeoJSON of buildings with heights, for ``obstacle_files``.

:func:`read_buildings` reads an extract (``.osm.pbf``, ``.osm``, ``.osm.bz2``,
... through pyosmium, the ``osm`` extra) and returns GeoJSON features: every
area tagged ``building`` (closed ways and multipolygon relations, holes kept:
courtyards stay open) and every ``building:part``, each with its height in
metres by the Simple 3D Buildings rules:

- ``height`` as tagged (metres unless a unit is written; the roof included);
  ``min_height`` (or ``building:min_level`` storeys) its bottom;
- else ``building:levels`` storeys plus ``roof:height`` (or ``roof:levels``
  storeys): *derived*;
- else the default height: *defaulted*.

A building whose parts are taller than the building's own height (or that has
none) takes its tallest part's height; parts inside their building are then
not written again (a prism from the ground up to the tallest part holds them
all), parts outside every building are written as buildings. The planner
stands every building on the ground (``min_height`` is kept in the
properties only): an overhang or a bridge is a solid block below it, never
free space that is not there.

The extract is untrusted input: a regular file of at most :data:`MAX_BYTES`.
Nothing here writes files or prints.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError
from .geodesy import FT_PER_M
from .geojson import parse_length_ft

MAX_BYTES = 4_000_000_000          # a large city's extract is a few hundred MB
MAX_FEATURES = 2_000_000
SOURCES = ("tagged", "derived", "defaulted")


@dataclass(frozen=True)
class OsmOptions:
    """What to read: a (south, west, north, east) box in degrees (None: all), and the
    heights of buildings whose tags do not say."""

    bbox: tuple[float, float, float, float] | None = None
    default_height_ft: float = 30.0
    storey_height_ft: float = 10.0


@dataclass
class OsmBuildings:
    """The features, and how many heights were tagged, derived and defaulted."""

    features: list[dict[str, Any]] = field(default_factory=list)
    heights: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SOURCES, 0))
    parts_merged: int = 0
    skipped: int = 0                  # broken geometry, or heights that do not parse


def check_extract(path: Path) -> int:
    """The extract's size; refused unless it is a regular file within the cap."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read the extract: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{path}: not a regular file")
    if st.st_size > MAX_BYTES:
        raise InputError(f"{path}: {st.st_size:,} bytes; an extract is at most {MAX_BYTES:,}")
    return st.st_size


def height_m(tags: dict[str, str], o: OsmOptions) -> tuple[float, float, str]:
    """(height, min_height, source) in metres from a building's tags (ValueError: a tag
    that does not parse)."""
    storey_m = o.storey_height_ft / FT_PER_M

    def metres(key: str) -> float:
        return parse_length_ft(tags[key], key) / FT_PER_M

    def levels(key: str) -> float:
        return parse_length_ft(tags[key], key, unitless=True)

    bottom = metres("min_height") if "min_height" in tags else (
        levels("building:min_level") * storey_m if "building:min_level" in tags else 0.0)
    if "height" in tags:
        top, source = metres("height"), "tagged"
    elif "building:levels" in tags:
        roof = metres("roof:height") if "roof:height" in tags else (
            levels("roof:levels") * storey_m if "roof:levels" in tags else 0.0)
        top, source = levels("building:levels") * storey_m + roof, "derived"
    else:
        top, source = o.default_height_ft / FT_PER_M, "defaulted"
    if not 0 < top <= 30_000 or not 0 <= bottom < top:
        raise ValueError(f"height {top:g} m over {bottom:g} m is not a building's")
    return top, bottom, source


def read_buildings(path: Path, o: OsmOptions = OsmOptions()) -> OsmBuildings:
    """The buildings and building parts of the extract at ``path`` within ``o.bbox``."""
    check_extract(path)
    try:
        import osmium
    except ImportError:
        raise InputError("import-osm needs pyosmium: pip install 'ctgplan[osm]'") from None
    found = _areas(osmium, path, o)
    return _merge(found, o)


def _areas(osmium: Any, path: Path, o: OsmOptions) -> list[dict[str, Any]]:
    import shapely
    from shapely import wkb

    box = None if o.bbox is None else shapely.box(o.bbox[1], o.bbox[0], o.bbox[3], o.bbox[2])
    factory = osmium.geom.WKBFactory()
    out: list[dict[str, Any]] = []
    try:
        fp = osmium.FileProcessor(str(path)).with_areas()
        for a in fp:
            if not a.is_area() or not ("building" in a.tags or "building:part" in a.tags):
                continue
            try:
                geom = shapely.make_valid(wkb.loads(factory.create_multipolygon(a), hex=True))
            except (RuntimeError, shapely.errors.GEOSException):   # an unclosed ring: dropped
                out.append({"skip": True})
                continue
            if box is not None and not geom.intersects(box):
                continue
            out.append({"id": f"{'way' if a.from_way() else 'relation'}/{a.orig_id()}",
                        "tags": {t.k: t.v for t in a.tags}, "geom": shapely.set_precision(geom, 1e-7)})
            if len(out) > MAX_FEATURES:
                raise InputError(f"{path}: more than {MAX_FEATURES:,} buildings; take a smaller --bbox")
    except RuntimeError as exc:           # libosmium: not an OSM file, or a broken one
        raise InputError(f"{path}: not a readable OpenStreetMap extract ({exc})") from None
    return out


def _merge(found: list[dict[str, Any]], o: OsmOptions) -> OsmBuildings:
    import shapely

    res = OsmBuildings()
    res.skipped = sum(1 for f in found if f.get("skip"))
    rows = []
    for f in found:
        if f.get("skip"):
            continue
        try:
            top, bottom, source = height_m(f["tags"], o)
        except ValueError:
            res.skipped += 1
            continue
        part = "building" not in f["tags"] or f["tags"].get("building") == "no"
        rows.append({**f, "top": top, "bottom": bottom, "source": source, "part": part})
    buildings = [r for r in rows if not r["part"]]
    tree = shapely.STRtree([b["geom"].buffer(5e-6) for b in buildings])     # about 0.5 m
    for p in (r for r in rows if r["part"]):
        inside = [int(k) for k in tree.query(p["geom"], predicate="within")]
        if not inside:
            buildings.append(p)
            continue
        res.parts_merged += 1
        for k in inside:
            b = buildings[k]
            if b["source"] == "defaulted" or p["top"] > b["top"]:
                b["top"], b["source"] = p["top"], "derived" if b["source"] == "defaulted" else b["source"]
    for b in sorted(buildings, key=lambda r: (r["id"].split("/")[0], int(r["id"].split("/")[1]))):
        feat = _feature(b)
        if feat is None:
            res.skipped += 1
            continue
        res.heights[b["source"]] += 1
        res.features.append(feat)
    return res


def _feature(b: dict[str, Any]) -> dict[str, Any] | None:
    import shapely

    polys = list(getattr(b["geom"], "geoms", [b["geom"]]))
    polys = [g for g in polys if isinstance(g, shapely.Polygon) and not g.is_empty]
    if not polys:
        return None
    geom = polys[0] if len(polys) == 1 else shapely.MultiPolygon(polys)
    tags = b["tags"]
    props: dict[str, Any] = {"osm_id": b["id"], "building": tags.get("building", "part"),
                             "height": round(b["top"], 2), "height_source": b["source"]}
    if b["bottom"] > 0:
        props["min_height"] = round(b["bottom"], 2)
    if "name" in tags:
        props["name"] = tags["name"]
    return {"type": "Feature", "id": b["id"], "properties": props,
            "geometry": json.loads(shapely.to_geojson(geom))}


def to_geojson(res: OsmBuildings, source: str) -> str:
    """The FeatureCollection as text, with the attribution OpenStreetMap's licence asks."""
    doc = {"type": "FeatureCollection", "attribution": "(c) OpenStreetMap contributors, ODbL 1.0",
           "source": source, "features": res.features}
    return json.dumps(doc, separators=(",", ":"), sort_keys=True) + "\n"
