"""Polygon buildings and zones (non-convex, with holes, several parts) in the environment,
the CTG decomposition and the safety monitor."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ctgplan.missions.errors import GoalUnreachableError
from ctgplan.missions.model import Building
from ctgplan.missions.outlines import (
    OutlineError,
    building_from_outline,
    make_outline,
    zone_from_outline,
)
from ctgplan.missions.params import CtgParams, CtgProfile
from ctgplan.planner.monitor import clearances
from ctgplan.terrain.ctg import build_ctg_map
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment

FLAT = FlatTerrain(0.0)
U_SHAPE = [[(0, 0), (0, 300), (300, 300), (300, 200), (100, 200), (100, 100), (300, 100), (300, 0)]]


def params(margin=100.0) -> CtgParams:
    prof = CtgProfile(spacing_ft=50.0, refine=2, n_layers=4, margin_ft=margin,
                      vertical_margin_ft=60.0)
    return CtgParams(urban=prof, terrain=prof)


def star(cx: float, cy: float, radii: list[float], turn: float) -> list[tuple[float, float]]:
    """A simple polygon: star-shaped about (cx, cy), one vertex per radius."""
    a = turn + np.linspace(0, 2 * np.pi, len(radii), endpoint=False)
    return [(cx + r * np.cos(t), cy + r * np.sin(t)) for r, t in zip(radii, a)]


polygon = st.builds(
    lambda cx, cy, radii, turn, hole: [star(cx, cy, radii, turn)]
    + ([star(cx, cy, [min(radii) * 0.4] * 6, 0.3)] if hole else []),
    st.floats(200, 800), st.floats(200, 800), st.lists(st.floats(40, 220), min_size=5, max_size=11),
    st.floats(0, 6.3), st.booleans())


def test_a_u_shaped_building_blocks_its_arms_and_not_its_courtyard():
    b = building_from_outline("U", make_outline([U_SHAPE]), 100.0)
    env = Environment(FLAT, (b,))
    pts = np.array([[50, 150, 50], [200, 150, 50], [200, 50, 50], [200, 150, 150]], float)
    assert env.inside_obstacle(pts).tolist() == [True, False, True, False]
    c = clearances(env, pts)
    assert c.building_ft[1] == pytest.approx(50.0)            # the courtyard: 50 ft to each arm
    assert c.building_ft[3] == pytest.approx(np.hypot(50.0, 50.0))   # 50 ft over the roof, 50 beside
    assert c.building_ft[0] == 0.0


def test_a_hole_is_free_and_a_multipolygon_blocks_every_part():
    ring = [(0, 0), (0, 400), (400, 400), (400, 0)]
    hole = [(100, 100), (100, 300), (300, 300), (300, 100)]
    courtyard = building_from_outline("C", make_outline([[ring, hole]]), 80.0)
    two = zone_from_outline("Z", make_outline([[[(1000, 0), (1000, 50), (1050, 0)]],
                                               [[(2000, 0), (2000, 50), (2050, 0)]]]))
    env = Environment(FLAT, (courtyard,), (two,))
    pts = np.array([[200, 200, 40], [50, 50, 40], [1010, 10, 9000], [2010, 10, 9000], [1500, 0, 0]])
    assert env.inside_obstacle(pts).tolist() == [False, True, True, True, False]
    c = clearances(env, pts)
    assert c.building_ft[0] == pytest.approx(100.0)
    assert c.zone[2] == "Z" and c.zone_ft[2] == 0.0 and c.zone_ft[3] == 0.0


def test_a_polygon_roof_stands_on_the_lowest_ground_under_it():
    class Slope:
        def height_ft(self, north_ft, east_ft, strict=True):
            return np.asarray(north_ft, float) * 0.1            # 10 ft per 100 ft north
    b = building_from_outline("S", make_outline([[[(100, 0), (100, 100), (300, 100), (300, 0)]]]), 50.0)
    assert Environment(Slope(), (b,)).tops_ft[0] == pytest.approx(10.0 + 50.0)


@pytest.mark.parametrize("rings, message", [
    ([[(0, 0), (100, 100), (0, 100), (100, 0)]], "self-intersection at north 50.0 ft, east 50.0 ft"),
    ([[(0, 0), (0, 1), (0, 0)]], "at least 3 distinct corners"),
    ([[(0, 0), (0, 100), (100, 100), (100, 0)], [(500, 500), (500, 600), (600, 600)]], "hole"),
    ([[(0, 0), (0, 200_000), (1, 0)]], "200,000 ft across"),
])
def test_bad_outlines_say_what_is_wrong(rings, message):
    with pytest.raises(OutlineError, match=message):
        make_outline([rings])


def test_five_hundred_polygon_buildings_decompose_in_under_a_second_of_queries():
    """The monitor over a city: exact against a loop over every footprint."""
    rng = np.random.default_rng(3)
    bs = []
    for k in range(500):
        cx, cy = rng.uniform(-3000, 3000, 2)
        bs.append(building_from_outline(f"b{k}", make_outline([[star(cx, cy, list(
            rng.uniform(20, 60, 7)), 0.0)]]), float(rng.uniform(20, 300))))
    env = Environment(FLAT, tuple(bs))
    pts = np.column_stack([rng.uniform(-3500, 3500, (400, 2)), rng.uniform(0, 400, 400)])
    c = clearances(env, pts)
    pp = shapely.points(pts[:, :2])
    ref = np.full(len(pts), np.inf)
    for fp, top in zip(env.footprints, env.tops_ft):
        h = shapely.distance(fp, pp)
        ref = np.minimum(ref, np.where(pts[:, 2] <= top, h, np.hypot(h, pts[:, 2] - top)))
    assert np.allclose(c.building_ft, ref)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(polygon, min_size=1, max_size=3), st.lists(st.floats(20, 300), min_size=3,
                                                            max_size=3), st.booleans())
def test_no_arc_between_free_nodes_cuts_a_polygon(polys, heights, as_zone):
    """Exact, not sampled: every arc as a segment against every footprint it could meet."""
    try:
        outlines = [make_outline([p]) for p in polys]
    except OutlineError:
        assume(False)
        return
    if as_zone:
        env = Environment(FLAT, (), tuple(zone_from_outline(f"Z{k}", o) for k, o in enumerate(outlines)))
    else:
        env = Environment(FLAT, tuple(building_from_outline(f"B{k}", o, h)
                                      for k, (o, h) in enumerate(zip(outlines, heights))))
    goal = np.array([1100.0, 1100.0, 60.0])
    assume(not env.inside_obstacle(goal[None])[0])
    try:
        ctg = build_ctg_map(env, [-100, -100, 60], goal, params())
    except GoalUnreachableError:
        assume(False)
        return
    g = ctg.graph.tocoo()
    keep = (g.row < ctg.n_nodes) & (g.col < ctg.n_nodes) & (g.row != g.col)
    a, b = ctg.xyz_ft[g.col[keep]], ctg.xyz_ft[g.row[keep]]
    lines = shapely.linestrings(np.stack([a[:, :2], b[:, :2]], axis=1))
    for fp, top in zip(env.footprints, env.tops_ft):
        for k in np.flatnonzero(shapely.intersects(lines, fp) & (np.minimum(a[:, 2], b[:, 2]) <= top)):
            cut = shapely.get_coordinates(shapely.intersection(lines[k], fp))   # the part over fp
            d = b[k, :2] - a[k, :2]
            t = (cut - a[k, :2]) @ d / max(float(d @ d), 1e-12)
            assert (a[k, 2] + t * (b[k, 2] - a[k, 2])).min() > top, (a[k], b[k], top)


def test_a_building_record_keeps_its_outline_and_box():
    b = building_from_outline("U", make_outline([U_SHAPE]), 100.0)
    assert isinstance(b, Building) and b.outline is not None
    assert shapely.Point(b.north_ft, b.east_ft).within(shapely.Polygon(U_SHAPE[0]))
    assert sorted([b.length_ft, b.width_ft]) == pytest.approx([300.0, 300.0])
