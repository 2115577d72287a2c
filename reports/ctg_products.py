"""``ctgplan ctg-map``: compute a waypoint's CTG map and write its four products."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..missions.errors import InputError
from ..missions.model import Mission
from ..terrain.world import World
from .ctg_export import write_geotiff, write_npz
from .ctg_figures import horizontal_figure, save, vertical_figure


@dataclass(frozen=True)
class CtgProducts:
    npz: Path
    tif: Path
    horizontal_png: Path
    vertical_png: Path
    n_nodes: int
    n_arcs: int
    waypoint: str


def default_waypoint(mission: Mission) -> str:
    """The first waypoint that is reached through a CTG map (types 1, 2, 6, 7)."""
    for wp in mission.waypoints:
        if wp.type.uses_ctg:
            return wp.name
    raise InputError(f"{mission.name}: no urban or terrain waypoint (types 1, 2, 6, 7) to map; "
                     "name one with --waypoint and choose --environment")


def make_ctg_products(mission: Mission, out_dir: Path, waypoint: str | None = None,
                      environment: str | None = None, z_ft: list[float] | None = None,
                      north_ft: list[float] | None = None) -> CtgProducts:
    """Build the map toward ``waypoint`` (default: the first mapped one) and write
    ``ctg.npz``, ``ctg.tif``, ``horizontal.png`` and ``vertical.png`` into ``out_dir``."""
    name = waypoint or default_waypoint(mission)
    names = [w.name for w in mission.waypoints]
    if name not in names:
        raise InputError(f"{mission.name}: no waypoint named {name!r}; the waypoints are "
                         f"{', '.join(names)}")
    world = World.from_mission(mission)
    ctg = world.ctg_map(name, environment)
    from_ft = world.leg_start_ft(name)
    costs = ctg.lattice_costs()
    out_dir.mkdir(parents=True, exist_ok=True)
    title = f"{mission.name}: time to {name}"
    return CtgProducts(
        npz=write_npz(ctg, costs, mission, name, from_ft, out_dir / "ctg.npz"),
        tif=write_geotiff(ctg, costs, mission, name, out_dir / "ctg.tif"),
        horizontal_png=save(horizontal_figure(ctg, costs, from_ft, title, z_ft),
                            out_dir / "horizontal.png"),
        vertical_png=save(vertical_figure(ctg, costs, title, north_ft), out_dir / "vertical.png"),
        n_nodes=ctg.n_nodes, n_arcs=ctg.n_arcs, waypoint=name)
