"""Every example mission loads; the thesis city block holds what the thesis says."""

from __future__ import annotations

from pathlib import Path

import pytest

from ctgplan.missions import load_mission
from ctgplan.terrain.world import World

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"

ALL = sorted(EXAMPLES.glob("*.yaml"))


@pytest.mark.parametrize("path", ALL, ids=[p.stem for p in ALL])
def test_every_example_loads_and_resolves_its_altitudes(path):
    mission = load_mission(path)
    world = World.from_mission(mission)
    assert mission.waypoints
    for wp in mission.waypoints:
        pos = world.position_ft(wp)
        assert pos[2] >= float(world.terrain.height_ft(wp.north_ft, wp.east_ft))


def test_city_block_is_the_thesis_block():
    m = load_mission(EXAMPLES / "city_block.yaml")
    assert len(m.buildings) == 5
    # 800 m x 800 m
    for b in m.buildings:
        assert 0 <= b.north_ft <= 800 / 0.3048 and 0 <= b.east_ft <= 800 / 0.3048
    # eq. (2.34): state0 = (750, 50, 7.5) m
    assert (m.start.north_ft, m.start.east_ft, m.start.alt_ft) == pytest.approx(
        (750 / 0.3048, 50 / 0.3048, 7.5 / 0.3048), abs=0.1)
    over = load_mission(EXAMPLES / "city_block_over.yaml")
    # eq. (2.35): state0 = (100, 100, 10) m
    assert (over.start.north_ft, over.start.east_ft, over.start.alt_ft) == pytest.approx(
        (100 / 0.3048, 100 / 0.3048, 10 / 0.3048), abs=0.1)
    top_layer = m.waypoints[0].alt_ft + m.params.ctg.urban.vertical_margin_ft
    tall = [b.name for b in m.buildings if b.height_ft > top_layer]
    low = [b.name for b in m.buildings if b.height_ft + m.params.ctg.clearance_ft < top_layer]
    assert len(tall) == 3 and len(low) == 2


def test_jacksboro_uses_the_dted_tile_and_all_waypoint_kinds():
    m = load_mission(EXAMPLES / "jacksboro.yaml")
    assert m.terrain.path.suffix == ".dt1"
    assert {w.type.environment for w in m.waypoints} == {"simple", "terrain", "contour"}
    assert m.buildings and m.no_fly_zones and m.events


def test_agl_over_the_sea_is_above_its_surface_unless_the_floor_is_off(tmp_path):
    text = (EXAMPLES / "juan_de_fuca.yaml").read_text()
    (tmp_path / "terrain").mkdir()
    (tmp_path / "terrain" / "salish_sea.tif").write_bytes(
        (EXAMPLES / "terrain" / "salish_sea.tif").read_bytes())
    off = tmp_path / "off.yaml"
    off.write_text(text.replace("{file: terrain/salish_sea.tif}",
                                "{file: terrain/salish_sea.tif, sea_level_floor: false}"))
    sea, land = (World.from_mission(load_mission(p)) for p in (EXAMPLES / "juan_de_fuca.yaml", off))
    w1 = load_mission(off).waypoints[0]
    assert sea.position_ft(w1)[2] == pytest.approx(200.0)          # above the surface
    assert land.position_ft(w1)[2] == pytest.approx(200.0 - 161.0, abs=1.0)   # above the floor


def test_sea_level_floor_is_for_terrain_files_only(tmp_path):
    from ctgplan.missions.errors import MissionError

    p = tmp_path / "m.yaml"
    p.write_text((EXAMPLES / "city_block.yaml").read_text().replace(
        "terrain: {flat_alt_ft: 0}", "terrain: {flat_alt_ft: 0, sea_level_floor: false}"))
    with pytest.raises(MissionError, match="sea_level_floor applies to a terrain file only"):
        load_mission(p)
