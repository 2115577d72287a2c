"""``ctgplan layout``: the Foxglove / Lichtblick layout for ctgplan logs."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .context import guarded, run_context


def layout(
    ctx: typer.Context,
    out: Path = typer.Option(Path("ctgplan-layout.json"), "--out", "-o", metavar="FILE",
                             help="The layout file to write; - for standard output."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing FILE."),
) -> None:
    """Write a Foxglove layout for ctgplan logs.

    In Foxglove (or Lichtblick): open the run's run.mcap, then Layouts >
    Import from file... and choose FILE. It shows the 3-D scene following the
    vehicle (buildings, zones, labelled waypoints, the flown track, the plan, the
    terrain; the CTG grid on demand), the Map with the vehicle's fixes and the
    mission's GeoJSON, plots of solve times, speed against the step's speed bound,
    AGL and distance to the waypoint, solver status, and the Log panel.

    Examples:

        ctgplan layout --out ctgplan-layout.json

        ctgplan layout -o ~/layouts/ctgplan.json --overwrite

        ctgplan layout -o - | jq '.configById | keys'
    """
    from ..reports.commands.layout import layout_text, write_layout

    run = run_context(ctx)
    with guarded(run):
        if out == Path("-"):
            sys.stdout.write(layout_text())
            return
        path = write_layout(out, overwrite)
    run.echo(f"wrote {path} (Foxglove layout: Layouts > Import from file)")
