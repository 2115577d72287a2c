"""The sight line's free region (``local_goal.corridor: region``, planner/free_region.py)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ctgplan.missions.model import Building, NoFlyZone
from ctgplan.planner.free_region import free_region
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment, convex_pieces

CLEARANCE_FT = 20.0


def _inside(region, pts):
    return np.all(pts @ region.normals_ne.T <= region.offsets_ft + 1e-6, axis=1)


def test_convex_footprints_stay_whole_and_the_others_become_triangles():
    box = shapely.box(0, 0, 10, 20)
    assert convex_pieces(box) == [box]
    ell = shapely.Polygon([(0, 0), (30, 0), (30, 10), (10, 10), (10, 30), (0, 30)])
    tris = convex_pieces(ell)
    assert len(tris) == 4 and abs(sum(t.area for t in tris) - ell.area) < 1e-9
    holed = shapely.box(0, 0, 50, 50).difference(shapely.box(20, 20, 30, 30))
    assert abs(sum(t.area for t in convex_pieces(holed)) - holed.area) < 1e-9


def test_the_region_between_two_walls_is_the_gap_less_the_clearance():
    # walls 200 ft either side of a line flown north: the region is the band of
    # +/-180 ft (a half-plane per wall), and the wall across the far end closes it
    walls = (Building("W", 500.0, -250.0, 1000.0, 100.0, 300.0),
             Building("E", 500.0, 250.0, 1000.0, 100.0, 300.0),
             Building("N", 1200.0, 0.0, 100.0, 600.0, 300.0))
    env = Environment(FlatTerrain(0.0), walls)
    r = free_region(env, np.array([0.0, 0.0, 100.0]), np.array([800.0, 0.0, 100.0]), 2000.0,
                    CLEARANCE_FT)
    assert r is not None and len(r.offsets_ft) == 3
    assert _inside(r, np.array([[500.0, 179.0], [500.0, -179.0], [1129.0, 0.0]])).all()
    assert not _inside(r, np.array([[500.0, 181.0], [500.0, -181.0], [1131.0, 0.0]])).any()
    # obstacles below the line's lower end (less the clearance) are no walls: a floor 20 ft
    # over their 300 ft roofs, level (the lowest plane over them under both ends)
    low = free_region(env, np.array([0.0, 0.0, 400.0]), np.array([800.0, 0.0, 330.0]), 2000.0,
                      CLEARANCE_FT)
    assert low is not None and len(low.offsets_ft) == 0 and low.floor is not None
    assert np.allclose(low.floor[0], [0.0, 0.0, -1.0]) and low.floor[1] == pytest.approx(-320.0)
    # and roofs far enough below what the plan comes down to are not in it at all
    assert free_region(env, np.array([0.0, 0.0, 400.0]), np.array([800.0, 0.0, 350.0]), 2000.0,
                       CLEARANCE_FT) is None
    assert free_region(env, np.array([0.0, 0.0, 100.0]), np.array([10.0, 0.0, 100.0]), 50.0,
                       CLEARANCE_FT) is None


# the u_trap's pocket: two arms (east -350..-270 and 270..350, north 700..1200) and the base
# across them (north 1160..1240)
POCKET = (Building("ARM-W", 950.0, -310.0, 500.0, 80.0, 400.0),
          Building("ARM-E", 950.0, 310.0, 500.0, 80.0, 400.0),
          Building("BASE", 1200.0, 0.0, 80.0, 700.0, 400.0))


def test_a_fast_vehicle_whose_line_turns_away_keeps_a_stop_in_its_region():
    # at the pocket's mouth, 66 ft/s north; the line to the goal round the west arm runs
    # south-west: the line's region ends a few feet ahead of the vehicle (the arm's south
    # wall), no plan keeps it, and nothing keeps the plan off the base
    env = Environment(FlatTerrain(0.0), POCKET)
    a, b = np.array([690.0, 4.0, 60.0]), np.array([613.0, -413.0, 67.0])
    stop = np.array([1200.0, 4.0, 60.0])          # past the base's wall: cut at its clearance
    line = free_region(env, a, b, 1000.0, CLEARANCE_FT)
    assert line is not None and not _inside(line, np.array([[800.0, 4.0]])).any()
    r = free_region(env, a, b, 1000.0, CLEARANCE_FT, stop_ft=stop)
    assert r is not None
    way = np.column_stack([np.linspace(690.0, 1139.0, 50), np.full(50, 4.0)])
    assert _inside(r, way).all() and not _inside(r, np.array([[1141.0, 4.0]])).any()
    # still free: every point of it keeps the clearance from every wall (a grid over it)
    pts = np.column_stack([g.ravel() for g in np.meshgrid(np.linspace(400, 1400, 101),
                                                          np.linspace(-600, 600, 121))])
    pts = pts[_inside(r, pts)]
    for fp in env.footprints:
        assert shapely.distance(fp, shapely.points(pts)).min() >= CLEARANCE_FT - 1e-6
    # a cut of no more than the margin leaves the line's region as it was
    same = free_region(env, a, b, 1000.0, CLEARANCE_FT, stop_ft=stop, stop_margin_ft=1e4)
    assert np.array_equal(same.offsets_ft, line.offsets_ft)


@st.composite
def scenes(draw):
    n = draw(st.integers(1, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    shapes = []
    for k in range(n):
        c = rng.uniform(-600, 600, 2)
        if rng.random() < 0.2:
            shapes.append(NoFlyZone(f"Z{k}", *c, rng.uniform(30, 150)))
        elif rng.random() < 0.3:    # a non-convex L outline
            x, y, w = *c, rng.uniform(40, 150)
            ring = ((x, y), (x + 2 * w, y), (x + 2 * w, y + w), (x + w, y + w), (x + w, y + 2 * w),
                    (x, y + 2 * w))
            shapes.append(Building(f"L{k}", x + w / 2, y + w / 2, 2 * w, 2 * w, 200.0,
                                   outline=((ring,),)))
        else:
            shapes.append(Building(f"B{k}", *c, *rng.uniform(20, 300, 2), 200.0,
                                   rng.uniform(0, 180)))
    a, b = rng.uniform(-700, 700, (2, 2))
    return shapes, np.r_[a, 100.0], np.r_[b, 100.0], rng


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_the_region_holds_the_segment_and_keeps_the_clearance_from_every_obstacle_near(scene):
    shapes, a, b, rng = scene
    env = Environment(FlatTerrain(0.0), tuple(s for s in shapes if isinstance(s, Building)),
                      tuple(s for s in shapes if isinstance(s, NoFlyZone)))
    seg = shapely.LineString([a[:2], b[:2]])
    reach = 1500.0
    # with a stop anywhere ahead of the start too (a vehicle moving off its line)
    stop = np.r_[a[:2] + rng.uniform(-600, 600, 2), a[2]]
    for r in (free_region(env, a, b, reach, CLEARANCE_FT),
              free_region(env, a, b, reach, CLEARANCE_FT, stop_ft=stop)):
        if r is None:
            continue
        assert _inside(r, np.linspace(a[:2], b[:2], 50)[:1]).all()
        pts = rng.uniform(-2500, 2500, (4000, 2))
        pts = pts[_inside(r, pts)]
        for fp in env.footprints:
            if fp.distance(shapely.Point(a[:2])) > reach or fp.distance(seg) <= 1e-6:
                continue        # out of reach, or crossed (a sight line never crosses one)
            d = shapely.distance(fp, shapely.points(pts))
            # an obstacle nearer the segment than the clearance bounds the region at the segment
            need = min(CLEARANCE_FT, fp.distance(seg), fp.distance(shapely.Point(a[:2])))
            assert len(d) == 0 or d.min() >= need - 1e-6
    line = free_region(env, a, b, reach, CLEARANCE_FT)
    if line is not None:
        assert _inside(line, np.linspace(a[:2], b[:2], 50)).all()


def test_the_stop_is_where_the_route_turns_past_the_sight_goal():
    from ctgplan.planner.local_goal import straight_beyond_ft

    # north 1,000 ft, down a CTG layer (the same line) at 600 ft, then east: seen from the
    # start up to 500 ft, the route runs on straight for 500 ft more, to the turn
    path = np.array([[0.0, 0, 60], [600.0, 0, 60], [600.0, 0, 33], [1000.0, 0, 33],
                     [1000.0, 400, 33]])
    p, goal = path[0], np.array([500.0, 0, 60])
    # (the arc length counts the 27 ft of descent; the 25 ft of tolerance lets the first
    # samples east of the turn count too, no more)
    assert 527.0 - 10.0 <= straight_beyond_ft(path, p, goal, 500.0, 25.0) <= 527.0 + 25.0
    # a route that turns right at the sight goal: no run-on
    bent = np.array([[0.0, 0, 60], [500.0, 0, 60], [500.0, 500, 60]])
    assert straight_beyond_ft(bent, p, goal, 500.0, 25.0) <= 25.0


class _Profile:
    """Ground along north only: ``fn(north)`` ft."""

    def __init__(self, fn):
        self.fn = fn

    def height_ft(self, north_ft, east_ft, strict=True):
        return self.fn(np.asarray(north_ft, float)) + 0.0 * np.asarray(east_ft, float)


def test_the_sight_check_flies_the_way_a_plan_does_not_the_straight_line():
    from ctgplan.planner.local_goal import flown_way_blocked

    # a slope of 1 in 2 from 500 ft north on: the straight line from 200 ft to a goal 150 ft
    # above the slope at 1,500 ft keeps 250 ft above the ground at 1,000 ft; a plan covering
    # the ground at 131 ft/s and climbing at 9.8 ft/s after a 1 s lag is at 265 ft there,
    # 15 ft above it: blocked with 100 ft of terrain clearance
    env = Environment(_Profile(lambda n: np.maximum(n - 500.0, 0.0) * 0.5))
    p, goal = np.array([0.0, 0.0, 200.0]), np.array([[1500.0, 0.0, 650.0]])
    assert not env.segment_blocked(p[None], goal, 0.0, 100.0)[0]
    assert flown_way_blocked(env, p, goal, 0.0, 100.0, 9.8, 131.0, 1.0)[0]
    # on a slope of 1 in 10 (the goal 150 ft above it, 50 ft above the vehicle) the plan's
    # climb keeps up: clear
    gentle = Environment(_Profile(lambda n: np.maximum(n - 500.0, 0.0) * 0.1))
    assert not flown_way_blocked(gentle, p, np.array([[1500.0, 0.0, 250.0]]), 0.0, 100.0,
                                 9.8, 131.0, 1.0)[0]
    # a ridge of 200 ft at 450-550 ft north, a goal at 150 ft beyond it: the straight line
    # from 330 ft passes 31 ft over the ridge at least; a plan descends first and meets it
    ridge = Environment(_Profile(lambda n: np.where(np.abs(n - 500.0) <= 50.0, 200.0, 0.0)))
    p, goal = np.array([0.0, 0.0, 330.0]), np.array([[1000.0, 0.0, 150.0]])
    assert not ridge.segment_blocked(p[None], goal, 0.0, 20.0)[0]
    assert flown_way_blocked(ridge, p, goal, 0.0, 20.0, 9.8, 131.0, 1.0)[0]


class _Fixed:
    """A CTG route that is one polyline whatever the point."""

    def __init__(self, env, path):
        self.env, self._path = env, np.asarray(path, float)

    def path_to_goal(self, point):
        return np.vstack([np.asarray(point, float)[None], self._path[1:]])


def test_sight_turn_through_finds_the_way_round_the_corner_in_sight_of_the_goal():
    from ctgplan.planner.local_goal import sight_local_goal

    # north 600 ft along east = 0, then east 900 ft; a block fills the inside of the
    # turn (40 ft from the first street, 60 ft from the second): the vehicle sees the
    # corner, not the second street, and from the corner the second street is in sight
    block = Building("B", 280.0, 320.0, 520.0, 560.0, 300.0)
    env = Environment(FlatTerrain(0.0), (block,))
    route = _Fixed(env, [[0.0, 0, 100], [600.0, 0, 100], [600.0, 900, 100]])
    args = dict(reach_ft=2000.0, speed_limit=lambda d: 131.0, clearance_ft=CLEARANCE_FT,
                terrain_clearance_ft=0.0, brake_accel_fps2=6.0, lag_s=1.0,
                climb=(9.8, 131.0, 1.0))
    stop = sight_local_goal(route, env, np.array([0.0, 0, 100]), **args)
    assert stop is not None and stop.beyond_ft is None
    assert stop.goal_ft[0] == pytest.approx(600.0, abs=25.0) and abs(stop.goal_ft[1]) < 26.0
    through = sight_local_goal(route, env, np.array([0.0, 0, 100]), beyond=True, **args)
    assert through is not None and through.beyond_ft is not None
    assert through.goal_ft == pytest.approx(stop.goal_ft) and through.max_speed_fps == stop.max_speed_fps
    b = through.beyond_ft
    assert b[0] == pytest.approx(600.0) and b[1] >= 800.0 and through.beyond_final == (b[1] == 900.0)
    assert through.beyond_way_ft == pytest.approx(
        np.linalg.norm(stop.goal_ft[:2]) + np.linalg.norm(b[:2] - stop.goal_ft[:2]))
    assert through.beyond_speed_fps > stop.max_speed_fps
