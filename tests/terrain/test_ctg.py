"""The cost-to-go map: Bellman optimality, goal, unreachable nodes, walls, limits."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ctgplan.missions.errors import GoalBlockedError, GoalUnreachableError, WindowTooLargeError
from ctgplan.missions.model import Building, NoFlyZone
from ctgplan.missions.params import CtgParams, CtgProfile
from ctgplan.terrain.ctg import build_ctg_map
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment

FLAT = FlatTerrain(0.0)


def params(spacing=50.0, refine=2, layers=4, margin=200.0, vmargin=60.0, **kw) -> CtgParams:
    prof = CtgProfile(spacing_ft=spacing, refine=refine, n_layers=layers, margin_ft=margin,
                      vertical_margin_ft=vmargin)
    return CtgParams(urban=prof, terrain=prof, **kw)


def bellman_residual(ctg) -> np.ndarray:
    """cost[k] - min over arcs k -> n of (cost[n] + t(k -> n)), for every node k."""
    g = ctg.graph.tocsc()          # column k holds the arcs leaving k
    c = np.append(ctg.cost_s, 0.0)
    heads = g.indices
    val = c[heads] + g.data
    best = np.full(ctg.n_nodes, np.inf)
    col = np.repeat(np.arange(g.shape[1]), np.diff(g.indptr))
    np.minimum.at(best, col[col < ctg.n_nodes], val[col < ctg.n_nodes])
    with np.errstate(invalid="ignore"):
        return np.where(np.isinf(best) & np.isinf(ctg.cost_s), 0.0, ctg.cost_s - best)


def test_open_space_costs_are_the_hand_derived_octile_times():
    # no obstacles, one layer, goal on a coarse node: every node's time is the 8-connected
    # lattice distance / fast speed: (max - min) * 50 + min * 50 * sqrt(2), over 100 ft/s
    p = params(layers=1, margin=0.0)
    ctg = build_ctg_map(Environment(FLAT), [0, 0, 100], [500, 300, 100], p)
    d = np.abs(ctg.xyz_ft[:, :2] - [500, 300]) / 50
    octile = (np.max(d, 1) - np.min(d, 1) + np.sqrt(2) * np.min(d, 1)) * 50 / 100
    np.testing.assert_allclose(ctg.cost_s, octile, atol=1e-9)
    assert ctg.cost_at([[500, 300, 100]])[0] == 0.0
    # (0, 0) -> (500, 300): 4 straight cells and 6 diagonal ones
    assert ctg.cost_at([[0, 0, 100]])[0] == pytest.approx((4 * 50 + 6 * 50 * np.sqrt(2)) / 100)


def test_goal_is_zero_and_every_node_satisfies_bellman():
    env = Environment(FLAT, (Building("W", 500, 500, 40, 600, 300, 0),),
                      (NoFlyZone("Z", 200, 800, 80),))
    ctg = build_ctg_map(env, [0, 500, 50], [1000, 500, 50], params(margin=500))
    assert ctg.cost_at([ctg.goal_ft])[0] == 0.0
    assert np.isfinite(ctg.cost_s).all()
    assert np.abs(bellman_residual(ctg)).max() < 1e-9
    # the next node is the argmin of the Bellman equation
    k = np.flatnonzero(ctg.next_node < ctg.n_nodes)[:500]
    nxt = ctg.next_node[k]
    t = ctg.graph[nxt, k]
    np.testing.assert_allclose(ctg.cost_s[k], ctg.cost_s[nxt] + t, atol=1e-9)


def test_routes_around_a_wall_that_the_straight_line_crosses():
    wall = Building("W", 500, 500, 40, 600, 300, 0)   # 600 ft across the way, above all layers
    env = Environment(FLAT, (wall,))
    start, goal = [0, 500, 50], [1000, 500, 50]
    ctg = build_ctg_map(env, start, goal, params(margin=500))
    path = ctg.path_to_goal(start)
    line = shapely.LineString(path[:, :2])
    assert not line.intersects(env.footprints[0])
    assert shapely.LineString([start[:2], goal[:2]]).intersects(env.footprints[0])
    assert np.allclose(path[-1], goal)
    # around the wall: at least the detour past its end (300 ft aside) at the fast speed
    detour_ft = 2 * np.hypot(500, 300 + 20)
    assert ctg.cost_at([start])[0] >= detour_ft / 100.0


def test_low_building_is_flown_over_when_faster():
    low = Building("L", 500, 500, 40, 2000, 20, 0)    # 20 ft high, 2000 ft wide
    ctg = build_ctg_map(Environment(FLAT, (low,)), [0, 500, 100], [1000, 500, 100],
                        params(layers=3, vmargin=40))
    path = ctg.path_to_goal([0, 500, 100])
    assert shapely.LineString(path[:, :2]).intersects(ctg.env.footprints[0])
    over = path[np.array([ctg.env.footprints[0].contains(shapely.Point(p[:2])) for p in path])]
    assert (over[:, 2] > 20 + ctg.decomposition.clearance_ft).all()


def test_enclosed_nodes_cannot_reach_the_goal():
    walls = (Building("N", 700, 500, 20, 420, 500, 0), Building("S", 300, 500, 20, 420, 500, 0),
             Building("E", 500, 700, 420, 20, 500, 0), Building("W", 500, 300, 420, 20, 500, 0))
    ctg = build_ctg_map(Environment(FLAT, walls), [0, 0, 50], [1200, 1200, 50],
                        params(margin=300))
    inside = np.all(np.abs(ctg.xyz_ft[:, :2] - 500) < 200, axis=1)
    assert inside.any()
    assert np.isinf(ctg.cost_s[inside]).all() and (ctg.next_node[inside] == -1).all()
    assert np.isfinite(ctg.cost_s[~inside]).all()
    assert np.isinf(ctg.cost_at([[500, 500, 50]])[0])
    assert np.abs(bellman_residual(ctg)).max() < 1e-9


def test_goal_inside_an_obstacle_or_below_ground_is_an_error():
    env = Environment(FLAT, (Building("B1", 500, 500, 100, 100, 80, 0),), (NoFlyZone("Z1", 0, 900, 50),))
    with pytest.raises(GoalBlockedError, match="inside B1"):
        build_ctg_map(env, [0, 0, 50], [500, 500, 50], params())
    with pytest.raises(GoalBlockedError, match="inside Z1"):
        build_ctg_map(env, [0, 0, 50], [0, 900, 5000], params())
    with pytest.raises(GoalBlockedError, match="below the ground"):
        build_ctg_map(env, [0, 0, 50], [900, 0, -5], params())


def test_goal_boxed_in_is_unreachable():
    box = tuple(Building(n, 500 + dn, 500 + de, ln, wd, 500, 0) for n, dn, de, ln, wd in
                (("N", 25, 0, 10, 60), ("S", -25, 0, 10, 60), ("E", 0, 25, 60, 10), ("W", 0, -25, 60, 10)))
    with pytest.raises(GoalUnreachableError, match="no node of the CTG window can reach the goal"):
        build_ctg_map(Environment(FLAT, box), [0, 0, 50], [510, 510, 50], params())


def test_window_larger_than_allowed_is_refused():
    p = params(max_window_area_ft2=1.0e6)
    with pytest.raises(WindowTooLargeError, match="planner.ctg.max_window_area_ft2"):
        build_ctg_map(Environment(FLAT), [0, 0, 50], [5000, 0, 50], p)
    with pytest.raises(WindowTooLargeError, match="planner.ctg.max_nodes"):
        build_ctg_map(Environment(FLAT), [0, 0, 50], [5000, 0, 50], params(max_nodes=1000))


def test_finer_slower_nodes_next_to_obstacles_coarser_faster_in_the_open():
    env = Environment(FLAT, (Building("B", 500, 500, 100, 100, 500, 0),))
    p = params()
    ctg = build_ctg_map(env, [0, 0, 50], [1000, 1000, 50], p)
    dec = ctg.decomposition
    d = env.obstacle_distance_ft(ctg.xyz_ft)
    fine = (ctg.lattice_index[:, 1] % 2 == 1) | (ctg.lattice_index[:, 2] % 2 == 1)
    assert fine.any() and (d[fine] <= p.near_obstacle_ft + 1e-6).all()
    assert (ctg.speed_fps[d <= p.near_obstacle_ft - 30] == p.slow_speed_fps).all()
    assert (ctg.speed_fps[d > p.near_obstacle_ft + 40] == p.fast_speed_fps).all()
    assert dec.window.fine_ft == 25.0 and dec.window.coarse_ft == 50.0


def test_descent_direction_points_downhill():
    ctg = build_ctg_map(Environment(FLAT), [0, 0, 50], [1000, 0, 50], params(layers=1))
    d = ctg.descent_direction([[100, 0, 50], [1000, 0, 50]])
    np.testing.assert_allclose(d[0], [1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(d[1], [0, 0, 0])


building = st.builds(
    lambda n, e, ln, w, h, hd, k: Building(f"B{k}", n, e, ln, w, h, hd),
    st.floats(100, 900), st.floats(100, 900), st.floats(20, 300), st.floats(20, 300),
    st.floats(10, 400), st.floats(0, 180), st.integers(0, 10**6))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(building, min_size=1, max_size=4, unique_by=lambda b: b.name))
def test_no_arc_enters_an_obstacle_and_costs_obey_bellman_and_the_speed_bound(buildings):
    env = Environment(FLAT, tuple(buildings))
    goal = np.array([1000.0, 1000.0, 60.0])
    assume(not env.inside_obstacle(goal[None])[0])
    p = params(margin=100)
    try:
        ctg = build_ctg_map(env, [0, 0, 60], goal, p)
    except GoalUnreachableError:
        assume(False)
        return
    g = ctg.graph.tocoo()
    keep = (g.row < ctg.n_nodes) & (g.col < ctg.n_nodes)
    a, b = ctg.xyz_ft[g.col[keep]], ctg.xyz_ft[g.row[keep]]
    t = np.linspace(0, 1, 9)[1:-1]
    pts = (a[:, None] + (b - a)[:, None] * t[None, :, None]).reshape(-1, 3)
    assert not env.inside_obstacle(pts).any()
    assert np.abs(bellman_residual(ctg)).max() < 1e-9
    finite = np.isfinite(ctg.cost_s)
    h = np.linalg.norm(ctg.xyz_ft[finite, :2] - goal[:2], axis=1)
    assert (ctg.cost_s[finite] >= h / p.fast_speed_fps - 1e-9).all()
    dz = np.abs(ctg.xyz_ft[finite, 2] - goal[2])
    assert (ctg.cost_s[finite] >= dz / p.climb_speed_fps - 1e-9).all()


def _both_ways(monkeypatch, threshold: str, refine: int) -> dict:
    """The same map with the graph module's ``threshold`` at 10**9 and at 0 (both code paths),
    over a window with a building to fly over, one to go round and a no-fly zone."""
    from ctgplan.terrain import graph as graph_module

    env = Environment(FLAT, (Building("W", 500, 500, 40, 600, 300, 20), Building("L", 250, 250, 30, 80, 80, 0)),
                      (NoFlyZone("Z", 200, 800, 80),))
    maps = {}
    for limit in (10**9, 0):
        monkeypatch.setattr(graph_module, threshold, limit)
        maps[limit] = build_ctg_map(env, [0, 500, 50], [1000, 500, 50], params(margin=300, refine=refine))
    return maps


@pytest.mark.parametrize("refine", [1, 2, 3])
def test_numpy_and_compiled_slot_loops_build_the_same_graph(refine, monkeypatch):
    # small windows take the numpy loop, large ones the numba kernel: same arrays, bit for bit
    maps = _both_ways(monkeypatch, "NUMPY_MAX_NODES", refine)
    a, b = maps[10**9].graph, maps[0].graph
    assert a.nnz == b.nnz and maps[0].n_nodes > 1000
    for name in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(maps[10**9].cost_s, maps[0].cost_s)


@pytest.mark.parametrize("refine", [1, 2])
def test_the_implicit_search_finds_the_matrix_searchs_times_and_optimal_successors(refine, monkeypatch):
    # large windows are searched without the arc matrix (arcs generated as nodes settle):
    # the same time to the goal at every node, and every successor on a shortest path
    # (ties may pick another of equal time); checked on the matrix of the other path
    maps = _both_ways(monkeypatch, "IMPLICIT_MIN_NODES", refine)
    matrix, implicit = maps[10**9], maps[0]
    assert implicit.graph is None and implicit.n_nodes == matrix.n_nodes > 1000
    np.testing.assert_allclose(implicit.cost_s, matrix.cost_s, rtol=0, atol=1e-9)
    k = np.flatnonzero(implicit.next_node >= 0)
    assert np.array_equal(k, np.flatnonzero(matrix.next_node >= 0))
    nxt = implicit.next_node[k]
    t = np.asarray(matrix.graph[nxt, k]).ravel()
    cost = np.append(matrix.cost_s, 0.0)
    np.testing.assert_allclose(cost[k], cost[nxt] + t, atol=1e-9)
    assert (nxt != k).all()
    # its arc count: the arcs of the rows it settled (the nodes that reach the goal, and the goal)
    g = matrix.graph
    rows = np.repeat(np.arange(g.shape[0]), np.diff(g.indptr))
    settled = np.append(np.isfinite(matrix.cost_s), True)
    assert implicit.n_arcs == int(((g.indices != rows) & settled[rows]).sum())


@pytest.mark.parametrize("refine", [1, 2])
def test_the_bucket_search_finds_the_heaps_times_to_the_last_bit(refine, monkeypatch):
    # the matrix-free search settles nodes bucket by bucket (buckets narrower than the
    # shortest arc); the binary heap it replaced settles them one by one: the same floats,
    # the same arcs scanned, successors of equal time
    from ctgplan.terrain import _slots
    from ctgplan.terrain import graph as graph_module

    monkeypatch.setattr(graph_module, "IMPLICIT_MIN_NODES", 0)
    env = Environment(FLAT, (Building("W", 500, 500, 40, 600, 300, 20),), (NoFlyZone("Z", 200, 800, 80),))
    p = params(margin=300, refine=refine)
    bucket = build_ctg_map(env, [0, 500, 50], [1000, 500, 50], p)
    monkeypatch.setattr(_slots, "bucket_search", lambda *a: _slots.implicit_search(*a[:-1]))
    heap = build_ctg_map(env, [0, 500, 50], [1000, 500, 50], p)
    assert bucket.n_nodes == heap.n_nodes > 1000
    np.testing.assert_array_equal(bucket.cost_s, heap.cost_s)
    assert bucket.n_arcs == heap.n_arcs
    ok = heap.next_node >= 0
    np.testing.assert_array_equal(ok, bucket.next_node >= 0)
