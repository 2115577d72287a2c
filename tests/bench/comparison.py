"""The thesis's argument, measured: the CTG planner against the alternatives it
rejects, on the same closed loop (``make bench``).

Usage: python tests/bench/comparison.py [--out DIR] [--horizons 15,8]

1. Every mission of MISSIONS with ``guidance.planner`` = ctg, obstacle-milp and visibility
   (seed 0; the obstacle MILP also at the shorter horizons of ``--horizons``): outcome,
   mission time, time ratio to the lower bound, minimum building clearance, solve time
   median / p95 / max, the largest model (binaries).
2. The obstacle MILP's solve time against the faces in its model: from states along the CTG
   flights of the city block (5 buildings) and Helsinki (446 OpenStreetMap buildings), the k
   nearest buildings as faces (grown by the clearance; a polygon's convex hull); p95 per
   number of faces (one solve per state and k, the same states for every k).

Writes ``comparison.json``; the table of docs/guide/planners.md is read off it.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely

from ctgplan.missions import load_mission
from ctgplan.planner.milp.baseline import Face, build_baseline, building_faces
from ctgplan.planner.milp.formulation import Settings
from ctgplan.planner.milp.plan import extract
from ctgplan.planner.milp.single_goal import SingleGoal
from ctgplan.planner.milp.solve import SolverOptions, solve_model
from ctgplan.planner.vehicle import VehicleModel
from ctgplan.reports.commands.fly import FlyOptions, fly_mission
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import read_log
from ctgplan.terrain.world import World

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
MISSIONS = ("u_trap.yaml", "city_block.yaml", "city_tour.yaml")
PLANNERS = ("ctg", "obstacle-milp", "visibility")


def _row(s: dict) -> dict:
    st, size = s["solve_time_s"], s.get("model_size") or {}
    return {"outcome": s["outcome"], "mission_time_s": s["mission_time_s"], "time_ratio": s["time_ratio"],
            "min_clearance_buildings_ft": s["min_clearance"]["buildings_ft"], "incursions": s["incursions"],
            "fallbacks": s["fallbacks"], "solve_median_s": st["median"], "solve_p95_s": st["p95"],
            "solve_max_s": st["max"], "binaries_max": (size.get("n_binaries") or {}).get("max"),
            "max_limit_ratio": s["max_limit_ratio"], "reason": s["reason"]}


def fly_all(horizons: list[int]) -> list[dict]:
    out = []
    for mission in MISSIONS:
        runs = [(p, None) for p in PLANNERS] + [("obstacle-milp", h) for h in horizons[1:]]
        for planner, horizon in runs:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                s = fly_mission(EXAMPLES / mission, Path(tmp) / "run", FlyOptions(
                    horizon=horizon, overrides=(f"guidance.planner={planner}",)))
                wall = time.perf_counter() - t0
            out.append({"mission": mission, "planner": planner, "horizon": horizon or horizons[0],
                        "wall_s": wall, **_row(s)})
            print(json.dumps(out[-1]), flush=True)
    return out


def faces_against_time(mission: str, ks: tuple[int, ...], repeat_states: int = 12) -> list[dict]:
    """p95 of the obstacle MILP's solve against the number of faces in the model: from
    states of the mission's CTG flight toward its first waypoint, the k nearest buildings."""
    world = World.from_mission(load_mission(EXAMPLES / mission))
    m, p = world.mission, world.mission.params
    with tempfile.TemporaryDirectory() as tmp:
        fly_mission(EXAMPLES / mission, Path(tmp) / "run", FlyOptions())
        log = read_log(Path(tmp) / "run" / "run.mcap")
    x = np.concatenate([rows(s) for s in log.messages("/ctgplan/state")])
    states = x[np.linspace(20, len(x) - 60, repeat_states).astype(int)]
    vehicle = VehicleModel.from_params(p.vehicle, p.milp)
    goal = world.position_ft(m.waypoints[0])
    settings = Settings(p.milp.horizon_steps, p.milp.polygon_sides, p.milp.big_m, True, p.milp.limits)
    options = SolverOptions(p.milp.solver, p.milp.time_limit_s, p.milp.node_limit, p.milp.relative_gap,
                            p.milp.absolute_gap, p.milp.threads, 0)
    grown = [tuple(Face(f.normal, f.offset + p.ctg.clearance_ft)
                   for f in building_faces(b, float(top) - b.height_ft))
             for b, top in zip(m.buildings, world.env.tops_ft)]
    out = []
    for k in ks:
        times, faces, binaries, status = [], [], [], {}
        for x0 in states:
            here = shapely.Point(x0[0], x0[1])
            near = np.argsort([fp.distance(here) for fp in world.env.footprints[:len(m.buildings)]])[:k]
            obstacles = [list(grown[i]) for i in near]
            f = build_baseline(SingleGoal(vehicle, x0, goal, vehicle.max_speed_h_fps), obstacles, settings)
            r = solve_model(f.model, options)
            plan = extract(f, r)
            times.append(r.wall_time_s)
            status[str(r.status)] = status.get(str(r.status), 0) + 1
            faces.append(sum(len(o) for o in obstacles))
            binaries.append(plan.n_binaries)
        out.append({"mission": mission, "buildings": k, "faces": int(np.median(faces)), "status": status,
                    "binaries_median": float(np.median(binaries)),
                    "solve_median_s": float(np.median(times)), "solve_p95_s": float(np.percentile(times, 95)),
                    "solve_max_s": float(max(times))})
        print(json.dumps(out[-1]), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--horizons", default="15,8")
    args = ap.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    results = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
               "python": platform.python_version(), "runs": fly_all(horizons),
               "faces": faces_against_time("city_block.yaml", (0, 1, 2, 3, 4, 5))
               + faces_against_time("helsinki.yaml", (0, 5, 10, 20, 40), repeat_states=8)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "comparison.json").write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {args.out / 'comparison.json'}")


if __name__ == "__main__":
    main()
