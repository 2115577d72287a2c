"""An estimate, not a bound: how far a lower bound with the turns in it could raise a
CTG leg's bound (issue 11, Helsinki). Not part of ``make bench``.

The leg's shortest way (the visibility graph of ``planner.lower_bound``) is
taken as a chain of convex free regions, one per straight piece
(``planner.free_region`` around it, the CTG clearance kept). The flight is
sampled once a second with the acceleration's continuous-time relaxation
(v' = v + a, p' = p + v + a / 2 + e, |a| <= A, |e| <= A / 4, outer 16-gons),
|v| <= V at the samples; each sample lies in a region of the chain, never an
earlier one than the sample before, and in the next sample's region too (so
the way between two samples lies in one region). The least number of steps
with a feasible solution (SCIP) is printed for each T in turn.

Why it is only an estimate: the regions are an inner part of the free space
of one route class (the shortest way's), and the way between two samples is
held inside one region; a true lower bound needs the whole free space, every
route class and only what a continuous flight implies between samples.
Measured (session 13, Helsinki): KLUUVI 38 steps (the corner-blind bound's
horizontal part 17 s), KRUUNU from any entry 41-44 (22.3 s), KAMPPI 55 (37.5 s);
KAMPPI west of the centre (``--block 500 -150 430``) 51.

Usage: python tests/bench/turn_bound.py MISSION LEG T_FROM T_TO [--time-limit S]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import shapely
from ortools.linear_solver import pywraplp

from ctgplan.missions.loader import load_mission
from ctgplan.planner.free_region import free_region
from ctgplan.planner.lower_bound import convex_corners, kinematics, visibility_graph
from ctgplan.terrain.world import World

SIDES = 16
BIG_M_FT = 5000.0


def shortest_way(a, b, obstacles: list[shapely.Polygon]) -> np.ndarray:
    """The corners of the shortest way from ``a`` to ``b`` around ``obstacles`` (2-D)."""
    from scipy.sparse.csgraph import dijkstra

    pts, g = visibility_graph(a, b, obstacles, [convex_corners(o) for o in obstacles])
    _, pred = dijkstra(g, indices=0, return_predecessors=True)
    way, k = [pts[1]], 1
    while k != 0:
        k = int(pred[k])
        way.append(pts[k])
    return np.array(way[::-1])


def feasible(a, b, regions, steps: int, speed: float, accel: float, start_rest: bool,
             end_rest: bool, margin_ft: float, time_limit_s: float) -> int:
    s = pywraplp.Solver.CreateSolver("SCIP")
    s.SetTimeLimit(int(time_limit_s * 1000))
    inf = s.infinity()
    p = [[s.NumVar(-inf, inf, "") for _ in range(2)] for _ in range(steps + 1)]
    v = [[s.NumVar(-inf, inf, "") for _ in range(2)] for _ in range(steps + 1)]
    acc = [[s.NumVar(-inf, inf, "") for _ in range(2)] for _ in range(steps)]
    err = [[s.NumVar(-inf, inf, "") for _ in range(2)] for _ in range(steps)]
    ang = 2 * np.pi * np.arange(SIDES) / SIDES
    dirs = np.stack([np.cos(ang), np.sin(ang)], 1)
    outer = 1 / np.cos(np.pi / SIDES)
    for d in range(2):
        s.Add(p[0][d] == float(a[d]))
        if start_rest:
            s.Add(v[0][d] == 0)
        if end_rest:
            s.Add(v[steps][d] == 0)
    for k in range(steps):
        for d in range(2):
            s.Add(v[k + 1][d] == v[k][d] + acc[k][d])
            s.Add(p[k + 1][d] == p[k][d] + v[k][d] + 0.5 * acc[k][d] + err[k][d])
        for c in dirs:
            s.Add(c[0] * acc[k][0] + c[1] * acc[k][1] <= accel * outer)
            s.Add(c[0] * err[k][0] + c[1] * err[k][1] <= accel * outer / 4)
    for k in range(steps + 1):
        for c in dirs:
            s.Add(c[0] * v[k][0] + c[1] * v[k][1] <= speed * outer)
    for c in dirs:
        s.Add(c[0] * (p[steps][0] - b[0]) + c[1] * (p[steps][1] - b[1]) <= margin_ft * outer)
    n_reg = len(regions)
    z = [[s.BoolVar("") for _ in range(n_reg)] for _ in range(steps + 1)]
    for k in range(steps + 1):
        s.Add(sum(z[k]) == 1)
    s.Add(z[0][0] == 1)
    s.Add(z[steps][n_reg - 1] == 1)
    for k in range(steps):
        for r in range(1, n_reg):
            s.Add(sum(z[k + 1][r:]) >= sum(z[k][r:]))
    for k in range(steps + 1):
        for r, (normals, offsets) in enumerate(regions):
            for nn, bb in zip(normals, offsets):
                row = nn[0] * p[k][0] + nn[1] * p[k][1]
                s.Add(row <= bb + BIG_M_FT * (1 - z[k][r]))
                if k < steps:
                    s.Add(row <= bb + BIG_M_FT * (1 - z[k + 1][r]))
    return s.Solve()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission")
    ap.add_argument("leg", type=int)
    ap.add_argument("t_from", type=int)
    ap.add_argument("t_to", type=int)
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--block", type=float, nargs=3, metavar=("NORTH", "EAST", "RADIUS"),
                    action="append", default=[],
                    help="a disc the way may not cross (to take another route class), ft")
    args = ap.parse_args()
    w = World.from_mission(load_mission(args.mission))
    m = w.mission
    ends = [w.position_ft(m.start)] + [w.position_ft(p) for p in m.waypoints]
    a, b = ends[args.leg], ends[args.leg + 1]
    c = m.params.ctg
    top = max(a[2], b[2]) + c.profile(m.waypoints[args.leg].type.environment).vertical_margin_ft
    grown = shapely.union_all([shapely.buffer(fp, c.clearance_ft, quad_segs=2)
                               for fp, t in zip(w.env.footprints, w.env.tops_ft)
                               if t + c.clearance_ft > top])
    ends_pts = (shapely.Point(a[:2]), shapely.Point(b[:2]))
    limit = 1.6 * float(np.linalg.norm(b[:2] - a[:2]))
    obstacles = [shapely.Polygon(g.exterior) for g in getattr(grown, "geoms", [grown])]
    obstacles = [g for g in obstacles if not any(g.contains(q) for q in ends_pts)
                 and g.distance(ends_pts[0]) + g.distance(ends_pts[1]) <= limit]
    blocks = [shapely.Point(n, e).buffer(r) for n, e, r in args.block]      # (x, y) = (north, east)
    way = shortest_way(a[:2], b[:2], obstacles + blocks)
    regions = []
    for p0, p1 in zip(way[:-1], way[1:]):
        r = free_region(w.env, np.r_[p0, a[2]], np.r_[p1, a[2]], float(np.linalg.norm(p1 - p0)) + 300,
                        c.clearance_ft - 0.5)
        regions.append((np.zeros((0, 2)), np.zeros(0)) if r is None else (r.normals_ne, r.offsets_ft))
    k = kinematics(m.params)
    start_rest = args.leg == 0 or m.waypoints[args.leg - 1].type.hover
    end_rest = m.waypoints[args.leg].type.hover
    g = m.params.guidance
    margin = g.hover_margin_h_ft if end_rest else g.transition_margin_h_ft
    print("corners", np.round(way).astype(int).tolist())
    print(f"way {float(np.sum(np.linalg.norm(np.diff(way, axis=0), axis=1))):.0f} ft, "
          f"{len(regions)} regions, start at rest {start_rest}, end at rest {end_rest}", flush=True)
    names = {0: "feasible (optimal)", 1: "feasible", 2: "infeasible", 6: "not solved in time"}
    for steps in range(args.t_from, args.t_to + 1):
        t0 = time.perf_counter()
        status = feasible(a, b, regions, steps, k.speed_h_fps, k.accel_h_fps2, start_rest,
                          end_rest, margin, args.time_limit)
        print(f"{steps} steps: {names.get(status, status)} ({time.perf_counter() - t0:.1f} s)",
              flush=True)
        if status in (0, 1):
            break


if __name__ == "__main__":
    main()
