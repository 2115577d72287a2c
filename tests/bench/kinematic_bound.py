"""Can any flight fly a leg in T seconds? A valid kinematic relaxation with the turns in
it (issue 11, Helsinki). Not part of ``make bench``: SCIP does not yet decide it in
minutes (docs/experiments.md, "A leg's bound from its entry, and turning corners").

Every constraint is one that any flight of the leg lasting T seconds meets, so
"infeasible" proves the leg takes longer than T:

- samples h = T / N apart from the flown entry state (position and velocity, read
  from the log's leg record and truth samples);
- |v(k+1) - v(k)| <= A h, |p(k+1) - p(k) - h (v(k) + v(k+1)) / 2| <= A h^2 / 4 and
  |v| <= V (outer 16-gons of the circles);
- the last sample within the hover margin at the rest speed (a flight that arrives
  sooner can hover there, so the answer for T holds for every shorter time);
- every sample outside every building grown by the clearance less 0.5 ft, and M - 1
  points on each chord between samples outside the buildings grown by that less
  A h^2 / 8 (a path with |p''| <= A stays within A h^2 / 8 of its chord).

The buildings enter as convex pieces (a constrained Delaunay triangulation of each
non-convex footprint, merged while the union stays convex), lazily: solve, add the
pieces a sample or chord point of the solution lies in, solve again, until every
point is outside (a flight-like solution: feasible) or SCIP proves infeasibility.

Usage: python tests/bench/kinematic_bound.py MISSION LEG LOG T N M [--time-limit S]
(LEG: the waypoint's index, > 0; LOG: a flown run.mcap of the mission)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import shapely
from ortools.linear_solver import pywraplp

from ctgplan.missions.loader import load_mission
from ctgplan.planner.lower_bound import counted_footprints, kinematics
from ctgplan.reports.log.reader import read_log
from ctgplan.terrain.world import World

SIDES = 16
OUTER = 1 / np.cos(np.pi / SIDES)
DIRS = np.stack([np.cos(2 * np.pi * np.arange(SIDES) / SIDES),
                 np.sin(2 * np.pi * np.arange(SIDES) / SIDES)], 1)


def convex_pieces(world: World, leg: int) -> list[shapely.Polygon]:
    """The footprints the leg's map counts (tops above its top layer), in convex pieces."""
    m = world.mission
    wp = m.waypoints[leg]
    out: list[shapely.Polygon] = []
    for fp in counted_footprints(world, wp, world.position_ft(m.waypoints[leg - 1]),
                                 world.position_ft(wp)):
        if fp.convex_hull.area <= fp.area * (1 + 1e-9):
            out.append(fp)
        else:
            tris = shapely.constrained_delaunay_triangles(fp)
            out.extend(_merge_convex(list(getattr(tris, "geoms", []))))
    return out


def _merge_convex(polys: list[shapely.Polygon]) -> list[shapely.Polygon]:
    merged = True
    while merged:
        merged = False
        for i in range(len(polys)):
            for j in range(i + 1, len(polys)):
                if polys[i].intersection(polys[j]).length <= 1e-6:
                    continue
                u = shapely.union(polys[i], polys[j])
                if u.geom_type == "Polygon" and u.convex_hull.area <= u.area * (1 + 1e-9):
                    polys[i] = u
                    polys.pop(j)
                    merged = True
                    break
            if merged:
                break
    return polys


def halfplanes(poly: shapely.Polygon) -> tuple[np.ndarray, np.ndarray]:
    """Outward normals and offsets of a convex polygon: inside iff n . x <= o for all."""
    xy = np.asarray(shapely.orient_polygons(poly).exterior.coords)[:-1]     # ccw
    n, o = [], []
    for p0, p1 in zip(xy, np.roll(xy, -1, axis=0)):
        e = p1 - p0
        if np.linalg.norm(e) > 1e-9:
            nn = np.array([e[1], -e[0]]) / np.linalg.norm(e)
            n.append(nn)
            o.append(float(nn @ p0))
    return np.array(n), np.array(o)


def entry_state(log: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(north, east) and its velocity where the flight began the leg to ``name``."""
    d = read_log(log)
    t0 = next(x["t_s"] for x in d.messages("/ctgplan/leg") if x["waypoint"] == name)
    for s in d.messages("/ctgplan/state"):
        if s["t_s"][-1] >= t0 - 1e-9:
            i = int(np.searchsorted(s["t_s"], t0 - 1e-9))
            return (np.array([s["north_ft"][i], s["east_ft"][i]]),
                    np.array([s["v_north_fps"][i], s["v_east_fps"][i]]))
    raise SystemExit(f"{log}: no state at the start of {name}")


def decide(world: World, leg: int, p0: np.ndarray, v0: np.ndarray, t_s: float, n: int,
           m_chord: int, time_limit_s: float) -> str:
    p, g = world.mission.params, world.mission.params.guidance
    k = kinematics(p)
    acc, vmax, h = k.accel_h_fps2, k.speed_h_fps, t_s / n
    wp = world.mission.waypoints[leg]
    b = world.position_ft(wp)[:2]
    margin = g.hover_margin_h_ft if wp.type.hover else g.transition_margin_h_ft
    clear, delta = p.ctg.clearance_ft - 0.5, acc * h * h / 8
    pieces = convex_pieces(world, leg)
    grown = {0: [shapely.buffer(q, clear, quad_segs=2) for q in pieces],
             1: [shapely.buffer(q, max(clear - delta, 0.0), quad_segs=2) for q in pieces]}
    planes = {j: [halfplanes(q) for q in grown[j]] for j in (0, 1)}
    trees = {j: shapely.STRtree(grown[j]) for j in (0, 1)}
    print(f"{wp.name}: T {t_s} s, N {n} (h {h:.3f} s, chord within {delta:.2f} ft), M {m_chord}; "
          f"entry {np.round(p0, 1)} at {np.round(v0, 1)} ft/s; {len(pieces)} convex pieces",
          flush=True)
    s = pywraplp.Solver.CreateSolver("SCIP")
    s.SetTimeLimit(int(time_limit_s * 1000))
    inf = s.infinity()
    pos = [[s.NumVar(-inf, inf, "") for _ in range(2)] for _ in range(n + 1)]
    vel = [[s.NumVar(-inf, inf, "") for _ in range(2)] for _ in range(n + 1)]
    for d in range(2):
        s.Add(pos[0][d] == float(p0[d]))
        s.Add(vel[0][d] == float(v0[d]))
    for i in range(n):
        for c in DIRS:
            s.Add(sum(c[d] * (vel[i + 1][d] - vel[i][d]) for d in range(2)) <= acc * h * OUTER)
            s.Add(sum(c[d] * (pos[i + 1][d] - pos[i][d] - h * 0.5 * (vel[i][d] + vel[i + 1][d]))
                      for d in range(2)) <= acc * h * h / 4 * OUTER)
    for i in range(n + 1):
        for c in DIRS:
            s.Add(c[0] * vel[i][0] + c[1] * vel[i][1] <= vmax * OUTER)
    for c in DIRS:
        s.Add(c[0] * (pos[n][0] - b[0]) + c[1] * (pos[n][1] - b[1]) <= margin * OUTER)
        if wp.type.hover:
            s.Add(c[0] * vel[n][0] + c[1] * vel[n][1] <= g.rest_speed_fps * OUTER)
    big = 4 * float(np.linalg.norm(b - p0)) + vmax * t_s
    added: set[tuple[int, int, int]] = set()
    t_start = time.perf_counter()
    for rnd in range(500):
        status = s.Solve()
        if status not in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
            word = "INFEASIBLE: the leg takes longer" if status == pywraplp.Solver.INFEASIBLE \
                else f"undecided (status {status})"
            return f"round {rnd}: {word}; {len(added)} disjunctions, {time.perf_counter() - t_start:.0f} s"
        xy = np.array([[pos[i][d].solution_value() for d in range(2)] for i in range(n + 1)])
        new = 0
        for i in range(n + 1):
            for j in range(m_chord if i < n else 1):
                kind = 0 if j == 0 else 1
                x = xy[i] if j == 0 else (1 - j / m_chord) * xy[i] + (j / m_chord) * xy[i + 1]
                for q in trees[kind].query(shapely.Point(x), predicate="intersects"):
                    nn, oo = planes[kind][int(q)]
                    if (i, j, int(q)) in added or not np.all(nn @ x <= oo - 1e-6):
                        continue
                    pt = [(1 - j / m_chord) * pos[i][d] + (j / m_chord) * pos[i + 1][d] if j
                          else pos[i][d] for d in range(2)]
                    z = [s.BoolVar("") for _ in oo]
                    s.Add(sum(z) >= 1)
                    for zi, ni, oi in zip(z, nn, oo):
                        s.Add(ni[0] * pt[0] + ni[1] * pt[1] >= oi - big * (1 - zi))
                    added.add((i, j, int(q)))
                    new += 1
        if new == 0:
            return f"round {rnd}: FEASIBLE (flight-like samples); {len(added)} disjunctions"
        print(f"round {rnd}: +{new} disjunctions ({len(added)}), "
              f"{time.perf_counter() - t_start:.0f} s", flush=True)
    return "undecided after 500 rounds"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission")
    ap.add_argument("leg", type=int)
    ap.add_argument("log", type=Path)
    ap.add_argument("t_s", type=float)
    ap.add_argument("n", type=int)
    ap.add_argument("m_chord", type=int)
    ap.add_argument("--time-limit", type=float, default=120.0)
    args = ap.parse_args()
    world = World.from_mission(load_mission(args.mission))
    p0, v0 = entry_state(args.log, world.mission.waypoints[args.leg].name)
    print(decide(world, args.leg, p0, v0, args.t_s, args.n, args.m_chord, args.time_limit))


if __name__ == "__main__":
    main()
