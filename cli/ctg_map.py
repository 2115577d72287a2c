"""``ctgplan ctg-map``: compute and render the cost-to-go layers of a waypoint."""

from __future__ import annotations

import time
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from ..missions.names import CTG_ENVIRONMENTS
from .context import guarded, run_context

# The CTG decomposition profiles of ``planner.ctg``: the environments flown on a CTG map.
EnvironmentChoice = Enum("EnvironmentChoice", {e: e for e in CTG_ENVIRONMENTS}, type=str)  # type: ignore[misc]


def ctg_map(
    ctx: typer.Context,
    mission_file: Path = typer.Argument(..., metavar="MISSION", help="Mission YAML file."),
    waypoint: Optional[str] = typer.Option(
        None, "--waypoint", "-w", help="Waypoint to map (default: the first urban or terrain one)."),
    out: Optional[Path] = typer.Option(
        None, "--out", "-o", help="Output folder (default: out/ctg-<mission>-<waypoint>)."),
    z_ft: Optional[list[float]] = typer.Option(
        None, "--z", help="Altitude (ft MSL) of a horizontal layer to draw; repeat for several "
                          "(default: 4 layers spread over the window)."),
    north_ft: Optional[list[float]] = typer.Option(
        None, "--x", help="North coordinate (ft) of a vertical slice to draw; repeat for several "
                          "(default: 6 slices)."),
    environment: Optional[EnvironmentChoice] = typer.Option(
        None, "--environment", "-e", help="Decomposition profile (default: the waypoint type's)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace a map already in --out."),
    crs: str = typer.Option("utm", "--crs", metavar="CRS",
                            help="ctg.tif's coordinate reference system: utm (the mission origin's "
                                 "UTM zone, an EPSG code), local (the mission's own frame, ft) or "
                                 "any code such as EPSG:3857."),
) -> None:
    """Compute a waypoint's cost-to-go map and render its layers.

    Writes ctg.npz (grid, costs, axes, in the mission's frame), ctg.tif (one band
    per layer in seconds, in the UTM zone by default: it lands in QGIS with a known
    CRS; -1 where no cost), horizontal.png (thesis Fig. 2-3) and vertical.png
    (Fig. 2-4).

    Examples:

        ctgplan ctg-map missions/examples/city_block.yaml

        ctgplan ctg-map missions/examples/jacksboro.yaml -w W2 --z 1400 --z 1500 -o out/w2

    A folder that holds a map is replaced only with --overwrite.
    """
    from ..missions.loader import load_mission  # heavy: not for --help
    from ..reports.commands.ctg_map import default_out, default_waypoint, make_ctg_products

    run = run_context(ctx)
    with guarded(run):
        t0 = time.perf_counter()
        mission = load_mission(mission_file)
        name = waypoint or default_waypoint(mission)
        folder = out or default_out(mission, name)
        products = make_ctg_products(mission, folder, name,
                                     environment.value if environment else None, z_ft, north_ft,
                                     overwrite, crs)
        run.echo(f"{mission.name}: CTG map toward {products.waypoint}: {products.n_nodes} nodes, "
                 f"{products.n_arcs} arcs, {time.perf_counter() - t0:.1f} s")
        for path in (products.npz, products.tif, products.horizontal_png, products.vertical_png):
            run.echo(f"  wrote {path}")
