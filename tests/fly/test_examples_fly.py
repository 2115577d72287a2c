"""Every example mission flies to completion, safely, doing what its file says."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from ctgplan.missions.loader import load_mission
from ctgplan.terrain.obstacles import building_footprint

from .conftest import EXAMPLES

ALL = ["city_block.yaml", "city_block_over.yaml", "city_tour.yaml", "u_trap.yaml", "jacksboro.yaml",
       "juan_de_fuca.yaml", "helsinki.yaml"]


@pytest.mark.parametrize("mission", ALL)
def test_example_completes_with_zero_incursions(flown, mission):
    f = flown(mission)
    assert f.exit_code == 0, f.output
    s = f.summary
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["fallbacks"] == 0
    assert s["solve_status"] == {"optimal": s["solves"]}
    # the summary agrees with the log it was computed from
    assert not f.log.truncated and f.log.outcome["status"] == "completed"
    assert f.log.outcome["t_s"] == s["mission_time_s"]
    assert len(f.log.messages("/ctgplan/incursion")) == 0
    # every waypoint arrived at once, in order; a landing is the touchdown, not an arrival
    m = load_mission(EXAMPLES / mission)
    assert [a["waypoint"] for a in s["arrivals"]] == [w.name for w in m.waypoints]
    landed = f.transitions("touchdown")
    assert s["touchdown"] == ({"at": landed[-1]["transition"]["name"], "t_s": landed[-1]["t_s"]}
                              if landed else None)


def _inside(states, b):
    fp = building_footprint(b)
    return shapely.contains_xy(fp, states[:, 0], states[:, 1])


def test_city_block_from_eq_2_34_goes_around_the_tall_buildings(flown):
    f = flown("city_block.yaml")
    m = load_mission(EXAMPLES / "city_block.yaml")
    x = f.states()
    for b in m.buildings:
        if b.name.startswith("T"):
            assert not _inside(x, b).any(), f"flew over tall building {b.name}"
    assert x[:, 2].max() < min(b.height_ft for b in m.buildings if b.name.startswith("T"))
    assert f.summary["min_clearance"]["buildings_ft"] > m.params.ctg.clearance_ft


def test_city_block_from_eq_2_35_flies_over_the_low_buildings(flown):
    f = flown("city_block_over.yaml")
    m = load_mission(EXAMPLES / "city_block_over.yaml")
    x = f.states()
    for b in m.buildings:
        if b.name.startswith("L"):
            over = _inside(x, b)
            assert over.any(), f"went around low building {b.name}"
            assert (x[over, 2] > b.height_ft + 10.0).all()
    assert f.summary["min_clearance"]["buildings_ft"] > 10.0


def test_goal_behind_a_u_shaped_building_is_reached(flown):
    m = load_mission(EXAMPLES / "u_trap.yaml")
    start = np.array([m.start.north_ft, m.start.east_ft])
    goal = np.array([m.waypoints[0].north_ft, m.waypoints[0].east_ft])
    base = next(b for b in m.buildings if b.name == "BASE")
    # heading straight for the goal runs into the pocket of the U
    assert shapely.intersects(shapely.LineString([start, goal]), building_footprint(base))
    f = flown("u_trap.yaml")
    assert f.summary["outcome"] == "completed" and f.summary["incursions"] == 0
    x = f.states()
    assert np.hypot(*(x[-1, :2] - goal)) <= m.params.guidance.hover_margin_h_ft
    # it went around an arm: somewhere beside the U, farther out than the arms
    assert np.abs(x[:, 1]).max() > 310 + 40


def test_pop_up_building_drops_the_map_and_is_avoided(flown):
    f = flown("city_tour.yaml")
    events = [e for e in f.log.messages("/ctgplan/event") if e["description"] == "add building POP"]
    assert len(events) == 1 and events[0]["maps_dropped"] == ["E2"]
    maps = f.log.messages("/ctgplan/map")
    assert any(m["note"]["waypoint"] == "E2" and m["t_s"] == events[0]["t_s"] for m in maps)
    m = load_mission(EXAMPLES / "city_tour.yaml")
    pop = next(e.action.building for e in m.events if hasattr(e.action, "building"))
    x, t = f.states(), f.times()
    after = t >= events[0]["t_s"]
    d = shapely.distance(building_footprint(pop), shapely.points(x[after, :2]))
    assert d.min() > m.params.ctg.clearance_ft


def test_helsinki_threads_between_real_blocks_below_their_roofs(flown):
    """446 OpenStreetMap polygons: the legs fly below the roofs of the blocks beside them,
    outside every footprint (courtyards included), and the report draws the city."""
    f = flown("helsinki.yaml")
    m = load_mission(EXAMPLES / "helsinki.yaml")
    assert len(m.buildings) == 446 and all(b.outline is not None for b in m.buildings)
    from ctgplan.terrain.dem import FlatTerrain
    from ctgplan.terrain.obstacles import Environment
    env = Environment(FlatTerrain(30.0), m.buildings)
    x, phase = f.states(), f.phases()
    legs = x[phase == "leg"]
    assert len(legs) > 100
    # every sample outside every footprint it is not clearly above
    assert not env.inside_obstacle(legs[:, :3]).any()
    # threading: most leg samples fly beside (within 100 ft of) a building they are too low
    # to clear, and what they do fly over they clear by more than 10 ft
    clearance = m.params.ctg.clearance_ft
    pi, oi, h = env.near_pairs(legs[:, :3], 100.0)
    beside = np.zeros(len(legs), bool)
    beside[pi[env.tops_ft[oi] + clearance > legs[pi, 2]]] = True
    assert beside.mean() > 0.5, beside.mean()
    over = h == 0.0
    assert (legs[pi[over], 2] > env.tops_ft[oi[over]] + 10.0).all()
    assert f.summary["min_clearance"]["buildings_ft"] > 5.0


@pytest.mark.parametrize("mission", ALL)
def test_example_keeps_the_building_clearance_in_3d_measured_from_the_log(flown, mission):
    # every truth sample's 3-D distance to every building prism, computed here from the
    # footprints and tops (not the monitor's figure), >= the clearance less the tolerance
    from ctgplan.missions.citygen import prism_distance_ft
    from ctgplan.terrain.world import World

    f = flown(mission)
    world = World.from_mission(load_mission(EXAMPLES / mission))
    n = len(world.mission.buildings)
    if not n:
        pytest.skip(f"{mission} has no buildings")
    prisms = list(zip(world.env.footprints[:n], world.env.tops_ft[:n]))
    x = f.states()
    phase = f.phases()
    en_route = ~np.isin(np.char.partition(phase.astype(str), ":")[:, 0], ("takeoff", "landing"))
    least = float(prism_distance_ft(prisms, x[en_route, :3]).min())
    p = world.mission.params
    assert least >= p.ctg.clearance_ft - p.simulation.clearance_tolerance_ft, (mission, least)
    assert abs(least - f.summary["clearance"]["buildings"]["min_ft"]) < 0.5 or \
        least > f.summary["clearance"]["buildings"]["min_ft"]
