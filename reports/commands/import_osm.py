"""``import-osm``: an OpenStreetMap extract -> a GeoJSON of buildings with heights.

Reads the extract (``missions/osm.py``: a regular file within its cap),
and writes the FeatureCollection whole under a temporary name with the output
folder locked, checked again under the lock (``reports/files/outputs.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...missions.errors import InputError
from ...missions.osm import OsmOptions, read_buildings, to_geojson
from ..files.outputs import check_output_file, ensure_folder, locked_file, slug, write_bytes


@dataclass(frozen=True)
class ImportedOsm:
    path: Path
    buildings: int
    heights: dict[str, int]
    parts_merged: int
    skipped: int


def parse_bbox(text: str) -> tuple[float, float, float, float]:
    """``S,W,N,E`` in degrees."""
    try:
        s, w, n, e = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--bbox {text!r}: expected S,W,N,E in degrees, e.g. 60.16,24.93,60.18,24.96") from None
    if not (-90 <= s < n <= 90 and -180 <= w < e <= 180):
        raise InputError(f"--bbox {text!r}: need -90 <= S < N <= 90 and -180 <= W < E <= 180")
    return s, w, n, e


def import_osm(extract: Path, out: Path, o: OsmOptions, overwrite: bool = False) -> ImportedOsm:
    extract, out = Path(extract), Path(out)
    check_output_file(out, overwrite)               # refused before the extract is read
    ensure_folder(out.parent if str(out.parent) else Path("."))
    got = read_buildings(extract, o)
    if not got.features:
        where = "" if o.bbox is None else " within --bbox " + ",".join(f"{v:g}" for v in o.bbox)
        raise InputError(f"{extract}: no buildings{where}")
    text = to_geojson(got, slug(extract.name))
    with locked_file(out, overwrite, "import-osm"):    # checked again, held until the rename
        write_bytes(out, text)
    return ImportedOsm(out, len(got.features), got.heights, got.parts_merged, got.skipped)
