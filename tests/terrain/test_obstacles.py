"""Obstacles: rotated prisms and no-fly columns, vectorized clearance queries."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from ctgplan.missions.model import Building, NoFlyZone
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment, building_footprint


@dataclass(frozen=True)
class StepTerrain:
    """0 ft west of east = 500 ft, 1000 ft east of it (a cliff), for hand-derived checks."""

    def height_ft(self, north_ft, east_ft, strict=True):
        n, e = np.broadcast_arrays(np.asarray(north_ft, float), np.asarray(east_ft, float))
        return np.where(e > 500.0, 1000.0, 0.0)


B = Building("B", north_ft=0, east_ft=0, length_ft=200, width_ft=100, height_ft=50, heading_deg=90)
Z = NoFlyZone("Z", north_ft=1000, east_ft=0, radius_ft=100)


def env(terrain=FlatTerrain(10.0)):
    return Environment(terrain, (B,), (Z,))


def test_rotated_footprint_corners():
    # heading 90: the length runs east, so the footprint is 100 ft (north) x 200 ft (east)
    x0, y0, x1, y1 = building_footprint(B).bounds
    assert (x0, y0, x1, y1) == pytest.approx((-50, -100, 50, 100))
    r = building_footprint(Building("R", 0, 0, 200, 100, 10, heading_deg=45))
    assert r.area == pytest.approx(200 * 100)
    assert r.bounds[2] == pytest.approx((100 + 50) / np.sqrt(2))


def test_inside_building_depends_on_its_top_over_the_ground():
    e = env()
    pts = np.array([[0, 90, 59.0],     # inside: top = ground 10 + 50
                    [0, 90, 61.0],     # above the roof
                    [60, 0, 20.0],     # north of the footprint
                    [0, 110, 20.0]])   # east of it
    assert e.inside_obstacle(pts).tolist() == [True, False, False, False]
    # with 15 ft clearance the last three come within reach (mitred: square corners)
    assert e.inside_obstacle(pts, clearance_ft=15).tolist() == [True, True, True, True]
    assert e.tops_ft[0] == 60.0


def test_no_fly_zone_bars_the_whole_column():
    e = env()
    assert e.inside_obstacle([[1000, 99, 50_000.0], [1000, 101, 0.0]]).tolist() == [True, False]


def test_below_terrain_and_unknown_ground():
    e = env(StepTerrain())
    assert e.below_terrain([[0, 0, 5.0], [0, 600, 900.0], [0, 600, 1100.0]],
                           clearance_ft=50).tolist() == [True, True, False]

    @dataclass(frozen=True)
    class Holes:
        def height_ft(self, north_ft, east_ft, strict=True):
            return np.full(np.shape(north_ft), np.nan)

    assert Environment(Holes()).below_terrain([[0, 0, 1e6]]).tolist() == [True]


def test_segment_through_the_building_is_blocked_around_it_is_not():
    e = env()
    a = np.array([[-200, 0, 30.0], [-200, 0, 30.0], [-200, 0, 100.0]])
    b = np.array([[200, 0, 30.0], [-200, 300, 30.0], [200, 0, 100.0]])
    assert e.segment_blocked(a, b).tolist() == [True, False, False]


def test_distance_to_obstacles_counts_only_those_reaching_the_altitude():
    e = env()
    d = e.obstacle_distance_ft([[0, 300, 30.0], [0, 300, 70.0], [500, 0, 70.0]])
    assert d[0] == pytest.approx(200.0)           # east face of B at 100
    assert d[1] == pytest.approx(np.hypot(1000, 300) - 100, abs=0.5)  # B is below: Z counts
    assert d[2] == pytest.approx(400.0, abs=0.5)  # Z edge at 900 north


def test_free_disc_radius_sees_obstacles_and_terrain():
    e = env(StepTerrain())
    r = e.free_disc_radius_ft([[0, 300, 30.0], [0, 300, 2000.0], [3000, 0, 30]],
                              max_radius_ft=600, ring_step_ft=10)
    assert r[0] == pytest.approx(190.0, abs=10)    # building 200 ft west, cliff 200 ft east
    assert r[1] == pytest.approx(600.0)            # above everything but Z (700 ft away)
    assert r[2] == pytest.approx(500.0)            # the cliff at east 500 ft


@pytest.mark.parametrize("mission", ["city_block.yaml", "helsinki.yaml", "jacksboro.yaml"])
def test_inside_obstacle_one_by_one_or_by_one_query_is_the_same(mission):
    # few obstacles near the points are tested one by one (their bounds, then the exact
    # footprint), many by one STRtree query of every point: the same answer either way
    import shapely

    from ctgplan.missions.loader import load_mission
    from ctgplan.terrain.world import World

    m = load_mission(Path(__file__).resolve().parents[2] / "missions" / "examples" / mission)
    env = World.from_mission(m).env
    rng = np.random.default_rng(1)
    c = np.array([[b.north_ft, b.east_ft] for b in m.buildings]).mean(axis=0)
    for clearance, spread in ((0.0, 300.0), (20.0, 300.0), (20.0, 3000.0)):
        q = np.column_stack([c + rng.uniform(-spread, spread, (5000, 2)),
                             rng.uniform(float(np.nanmin(env.tops_ft)) - 200,
                                         float(np.nanmax(env.tops_ft[np.isfinite(env.tops_ft)])) + 50,
                                         5000)])
        pi, oi = env._tree(clearance).query(shapely.points(q[:, :2]), predicate="intersects")
        ref = np.zeros(len(q), bool)
        ref[pi[q[pi, 2] <= env.tops_ft[oi] + clearance]] = True
        assert ref.any() and np.array_equal(env.inside_obstacle(q, clearance), ref)
