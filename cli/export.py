"""``ctgplan export``: a flown run as a QGroundControl plan, GeoJSON, KML or CSV."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path

import typer

from .context import guarded, run_context

STDOUT = Path("-")


class Format(str, Enum):
    """What ``export`` writes (``reports.files.exports.FORMATS``)."""

    plan = "plan"
    geojson = "geojson"
    kml = "kml"
    csv = "csv"


class AltFrame(str, Enum):
    """The plan's altitude frame (``reports.files.exports.ALT_FRAMES``)."""

    msl = "msl"
    relative = "relative"
    terrain = "terrain"


def export(
    ctx: typer.Context,
    run_dir: Path = typer.Argument(..., metavar="RUN", help="A run folder (holding run.mcap) or a .mcap log."),
    fmt: Format = typer.Option(..., "--format", "-f", help="What to write."),
    out: Path = typer.Option(..., "--out", "-o", metavar="FILE",
                             help="The file to write; - for standard output."),
    tolerance_ft: float = typer.Option(10.0, "--tolerance-ft", min=0.1, max=10_000.0,
                                       help="plan: the route keeps every turn larger than this."),
    alt_frame: AltFrame = typer.Option(AltFrame.relative, "--alt-frame",
                                  help="plan: altitudes msl (frame 0), relative to home (3) or "
                                       "above terrain (10)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing FILE."),
) -> None:
    """Export a flown run for other tools.

    plan: a QGroundControl plan (take-off, the flown route simplified within
    --tolerance-ft with every waypoint kept, hover waypoints with a hold time,
    landing; no-fly zones, buildings and the operating area as geofences), to
    open in QGroundControl and upload. geojson: track, waypoints, buildings with
    heights, zones. kml: 3-D track and extruded obstacles for Google Earth. csv:
    one row per truth sample (time, lat, lon, altitude MSL and AGL, velocity,
    phase, waypoint).

    Examples:

        ctgplan export runs/city_block --format plan --out city_block.plan

        ctgplan export runs/jacksboro/run.mcap -f kml -o jacksboro.kml

        ctgplan export runs/city_block -f csv -o - | head
    """
    from ..reports.commands.export import export_run, export_string  # heavy: not for --help

    run = run_context(ctx)
    with guarded(run):
        if out == STDOUT:
            sys.stdout.write(export_string(run_dir, fmt.value, tolerance_ft, alt_frame.value))
            sys.stdout.flush()
            return
        got = export_run(run_dir, fmt.value, out, tolerance_ft, alt_frame.value, overwrite)
    run.echo(f"wrote {got.path} ({fmt.value}, {got.bytes:,} bytes, {got.samples} truth samples)")
