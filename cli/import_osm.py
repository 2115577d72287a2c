"""``ctgplan import-osm``: buildings from an OpenStreetMap extract, as GeoJSON a mission flies."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from .context import guarded, run_context


def import_osm(
    ctx: typer.Context,
    extract: Path = typer.Argument(..., metavar="EXTRACT",
                                   help="OpenStreetMap extract: .osm.pbf, .osm or .osm.bz2."),
    out: Path = typer.Option(..., "--out", "-o", metavar="BUILDINGS.geojson",
                             help="The GeoJSON file to write."),
    bbox: str | None = typer.Option(None, "--bbox", metavar="S,W,N,E",
                                    help="Only the buildings touching this box (degrees)."),
    default_height_ft: float = typer.Option(30.0, "--default-height-ft", min=0.1, max=100_000.0,
                                            help="Height of a building whose tags say none."),
    storey_height_ft: float = typer.Option(10.0, "--storey-height-ft", min=0.1, max=1_000.0,
                                           help="Height of one storey (building:levels, "
                                                "roof:levels, building:min_level)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing BUILDINGS.geojson."),
    as_json: bool = typer.Option(False, "--json", help="Print what was imported as JSON."),
) -> None:
    """Write the buildings and building parts of an extract as GeoJSON, with heights.

    Heights follow OpenStreetMap's Simple 3D Buildings: height (the roof included),
    else building:levels x the storey height plus roof:height (or roof:levels),
    else the default; a building takes its tallest part's height when that is
    higher. Multipolygons keep their holes (courtyards). The summary says how many
    heights were tagged, derived and defaulted. Name the file under a mission's
    obstacle_files (or pass it to import-plan --obstacles).

    Examples:

        ctgplan import-osm city.osm.pbf --bbox 60.164,24.935,60.179,24.953 --out city.geojson

        ctgplan import-osm city.osm.pbf --out city.geojson --default-height-ft 40 --storey-height-ft 11
    """
    from ..missions.osm import OsmOptions
    from ..reports.commands.import_osm import import_osm as run_import
    from ..reports.commands.import_osm import parse_bbox

    run = run_context(ctx)
    with guarded(run):
        o = OsmOptions(parse_bbox(bbox) if bbox else None, default_height_ft, storey_height_ft)
        got = run_import(extract, out, o, overwrite)
    h = got.heights
    if as_json:
        typer.echo(json.dumps({"geojson": str(got.path), "buildings": got.buildings, "heights": h,
                               "parts_merged": got.parts_merged, "skipped": got.skipped}))
    else:
        run.echo(f"wrote {got.path}: {got.buildings} buildings; heights {h['tagged']} tagged, "
                 f"{h['derived']} derived (levels, parts), {h['defaulted']} defaulted "
                 f"({default_height_ft:g} ft); {got.parts_merged} parts inside their buildings, "
                 f"{got.skipped} skipped (broken geometry or heights)")
