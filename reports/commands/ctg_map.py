"""``ctgplan ctg-map``: compute a waypoint's CTG map and write its four products."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...missions.errors import InputError
from ...missions.model import Mission
from ...terrain.world import World
from ..drawing.ctg_figures import horizontal_figure, save, vertical_figure
from ..files.ctg_export import target_crs, write_geotiff, write_npz
from ..files.outputs import locked_folder, slug, staged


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
                      north_ft: list[float] | None = None, overwrite: bool = False,
                      crs: str = "utm") -> CtgProducts:
    """Build the map toward ``waypoint`` (default: the first mapped one) and write
    ``ctg.npz``, ``ctg.tif`` (in ``crs``: utm, local or an EPSG code), ``horizontal.png``
    and ``vertical.png`` into ``out_dir`` (a folder that holds a map already: only with
    ``overwrite``)."""
    _refuse_existing(out_dir, overwrite)            # before the map is computed
    target_crs(mission, crs)                        # a bad --crs is refused before the map too
    name = waypoint or default_waypoint(mission)
    names = [w.name for w in mission.waypoints]
    if name not in names:
        raise InputError(f"{mission.name}: no waypoint named {name!r}; the waypoints are "
                         f"{', '.join(names)}")
    world = World.from_mission(mission)
    ctg = world.ctg_map(name, environment)
    from_ft = world.leg_start_ft(name)
    costs = ctg.lattice_costs()
    title = f"{mission.name}: time to {name}"
    with locked_folder(out_dir, "ctg-map"), staged(out_dir) as tmp:   # replaced whole, or not at all
        _refuse_existing(out_dir, overwrite)        # and again, under the lock
        write_npz(ctg, costs, mission, name, from_ft, tmp / "ctg.npz")
        write_geotiff(ctg, costs, mission, name, tmp / "ctg.tif", crs)
        save(horizontal_figure(ctg, costs, from_ft, title, z_ft), tmp / "horizontal.png")
        save(vertical_figure(ctg, costs, title, north_ft), tmp / "vertical.png")
    return CtgProducts(out_dir / "ctg.npz", out_dir / "ctg.tif", out_dir / "horizontal.png",
                       out_dir / "vertical.png", ctg.n_nodes, ctg.n_arcs, name)


def _refuse_existing(out_dir: Path, overwrite: bool) -> None:
    if not overwrite and any((out_dir / n).exists() for n in PRODUCTS):
        raise InputError(f"{out_dir}: already holds a CTG map; use --overwrite to replace it")


PRODUCTS = ("ctg.npz", "ctg.tif", "horizontal.png", "vertical.png")


def default_out(mission: Mission, waypoint: str) -> Path:
    """``out/ctg-<mission>-<waypoint>``, both names as safe slugs (never a path of their own)."""
    return Path("out") / f"ctg-{slug(mission.name)}-{slug(waypoint)}"
