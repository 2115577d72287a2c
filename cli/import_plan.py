"""``ctgplan import-plan``: a QGroundControl plan or QGC WPL 110 file as a mission file."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from .context import guarded, run_context


def import_plan(
    ctx: typer.Context,
    plan_file: Path = typer.Argument(..., metavar="PLAN",
                                     help="QGroundControl .plan, or a QGC WPL 110 .waypoints file."),
    out: Path = typer.Option(..., "--out", "-o", metavar="MISSION.yaml",
                             help="The mission file to write."),
    environment: str = typer.Option("urban", "--environment", "-e",
                                    help="Waypoint types: urban (1/6), terrain (2/7) or simple (0/3)."),
    terrain: Path | None = typer.Option(None, "--terrain", metavar="FILE",
                                        help="DEM (DTED, GeoTIFF): altitudes above terrain become "
                                             "contour waypoints (4/5)."),
    obstacles: list[Path] = typer.Option([], "--obstacles", metavar="GEOJSON",
                                         help="GeoJSON of buildings (repeat for several)."),
    default_height_ft: float | None = typer.Option(
        None, "--default-height-ft", min=0.1, max=100_000.0,
        help="Height of an --obstacles building with no height or building:levels [default: 30]."),
    storey_height_ft: float | None = typer.Option(
        None, "--storey-height-ft", min=0.1, max=1_000.0,
        help="Height of one storey, for buildings with building:levels only [default: 10]."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing MISSION.yaml."),
    as_json: bool = typer.Option(False, "--json", help="Print what was imported as JSON."),
) -> None:
    """Write a mission file from a QGroundControl plan, ready to edit and fly.

    Take-off (22), waypoints (16; with a hold time a hover point), loiters (17, 19),
    return to launch (20) and landing (21) become the mission's take-off, waypoints
    and landing; the home position its start; altitude frames 0 (MSL), 3 (relative
    to home) and 10 (above terrain) are kept. Geofence exclusion circles and
    polygons become no-fly zones, inclusion ones the operating area. Every item
    with no meaning here (camera, servo, jump, speed, rally points) is listed, one
    line each, on stderr and at the top of the mission file.

    Examples:

        ctgplan import-plan survey.plan --out survey.yaml --obstacles city.geojson

        ctgplan import-plan survey.plan --out survey.yaml --obstacles city.geojson \
            --default-height-ft 45 --storey-height-ft 11

        ctgplan import-plan hills.waypoints --out hills.yaml -e terrain --terrain dem.tif
    """
    from ..reports.commands.import_plan import import_plan as run_import  # heavy: not for --help

    run = run_context(ctx)
    with guarded(run):
        got = run_import(plan_file, out, environment, terrain, tuple(obstacles), overwrite,
                         default_height_ft, storey_height_ft)
    for w in got.warnings:
        typer.echo(f"{plan_file}: warning: {w}", err=True)
    if as_json:
        typer.echo(json.dumps({"mission": str(got.path), "waypoints": got.waypoints,
                               "no_fly_zones": got.no_fly_zones,
                               "operating_area": got.operating_area, "warnings": got.warnings}))
    else:
        run.echo(f"wrote {got.path}: {got.waypoints} waypoints, {got.no_fly_zones} no-fly zones, "
                 f"{got.operating_area} operating-area shapes, {len(got.warnings)} items not imported")
