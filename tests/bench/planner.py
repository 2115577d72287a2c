"""Planner benchmarks: build + solve times of the MILP formulations (``make bench``).

Usage: python tests/bench/planner.py [--out DIR] [--instances N] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ctgplan.missions.params import MilpParams, VehicleParams
from ctgplan.planner.milp.contour import Contour, build_contour
from ctgplan.planner.milp.formulation import Settings
from ctgplan.planner.milp.multi_waypoint import (
    MultiWaypoint,
    build_multi_waypoint,
    complete_multi_waypoint,
)
from ctgplan.planner.milp.plan import extract
from ctgplan.planner.milp.single_goal import SingleGoal, build_single_goal, solve_single_goal
from ctgplan.planner.milp.solve import SolverOptions, solve_model
from ctgplan.planner.milp.terrain_fit import TerrainFit, build_terrain_fit, fitted_profile
from ctgplan.planner.vehicle import VehicleModel

SETS = {
    "identical": VehicleParams(),                                   # thesis §2.5: one LTI pair
    "distinct": VehicleParams(max_accel_h_hover_fps2=3.0, max_accel_h_cruise_fps2=6.5),
}


def instances(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seeded starts (random velocity up to 60 ft/s) and local goals 50-600 ft away."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x0 = np.zeros(9)
        x0[2] = 100.0
        speed, heading = rng.uniform(0, 60), rng.uniform(0, 2 * np.pi)
        x0[3:5] = speed * np.array([np.cos(heading), np.sin(heading)])
        d, bearing = rng.uniform(50, 600), rng.uniform(0, 2 * np.pi)
        goal = np.array([d * np.cos(bearing), d * np.sin(bearing), 100 + rng.uniform(-40, 40)])
        out.append((x0, goal))
    return out


def stats(xs: list[float]) -> dict:
    a = np.asarray(xs)
    return {"median_s": float(np.median(a)), "p95_s": float(np.percentile(a, 95)),
            "max_s": float(a.max()), "n": len(a)}


def run_set(vehicle: VehicleModel, insts, horizon: int, fast: bool, options: SolverOptions) -> dict:
    totals, statuses, objectives = [], {}, []
    for x0, goal in insts:
        t0 = time.perf_counter()
        p, s = SingleGoal(vehicle, x0, goal), Settings(horizon=horizon, fast=fast)
        if fast:
            plan = solve_single_goal(p, s, options)
        else:
            f = build_single_goal(p, s)
            plan = extract(f, solve_model(f.model, options))
        totals.append(time.perf_counter() - t0)
        statuses[plan.status.value] = statuses.get(plan.status.value, 0) + 1
        objectives.append(plan.objective)
    return {**stats(totals), "statuses": statuses, "objectives": objectives}


def closed_loop(vehicle: VehicleModel, steps: int, warm: bool) -> dict:
    """A 100+-step receding-horizon run toward a far hover goal, with or without warm starts.

    The plant is the planning model itself (the closed-loop simulator is `fly`'s);
    the goal is a hover arrival (stay within 5 ft), so the run ends at rest there.
    """
    x = np.zeros(9)
    x[2] = 100.0
    goal = np.array([3000.0, 1500.0, 150.0])
    s = Settings(horizon=15)
    times, prev, hinted = [], None, 0
    for _ in range(steps):
        p = SingleGoal(vehicle, x, goal, margin_h_ft=5.0, margin_z_ft=5.0, stay=True)
        t0 = time.perf_counter()
        shifted = np.vstack([prev[1:], prev[-1:]]) if warm and prev is not None else None
        plan = solve_single_goal(p, s, SolverOptions(time_limit_s=3.0), shifted)
        times.append(time.perf_counter() - t0)
        hinted += int(plan.hinted)
        prev = plan.inputs
        x = vehicle.step(x, plan.inputs[0], bool(plan.hover[0]) if plan.hover is not None else True)
    return {**stats(times), "steps": steps, "hinted": hinted,
            "final_distance_ft": float(np.linalg.norm(x[:3] - goal))}


def closed_loop_two_waypoint(vehicle: VehicleModel, seed: int, warm: bool, steps: int = 30
                             ) -> dict:
    """A receding-horizon run through two waypoints within the horizon's reach (the
    two-waypoint formulation of a simple transition), the last plan shifted as the hint
    or not; the plant is the planning model."""
    rng = np.random.default_rng(seed)
    goals = np.array([[rng.uniform(300, 700), rng.uniform(-300, 300), 100.0],
                      [rng.uniform(900, 1300), rng.uniform(-500, 500), 120.0]])
    x = np.zeros(9)
    x[2] = 100.0
    s = Settings(horizon=15)
    times, prev = [], None
    for _ in range(steps):
        p = MultiWaypoint(vehicle, x, goals, 0.6 * vehicle.max_speed_h_fps, 5.0, 5.0)
        t0 = time.perf_counter()
        f = build_multi_waypoint(p, s)
        hint = complete_multi_waypoint(p, s, f, prev) if warm and prev is not None else None
        plan = extract(f, solve_model(f.model, SolverOptions(time_limit_s=3.0), hint))
        times.append(time.perf_counter() - t0)
        if plan.inputs is None or plan.arrival_steps[-1] == 0:
            break
        prev = np.vstack([plan.inputs[1:], plan.inputs[-1:]])
        x = vehicle.step(x, plan.inputs[0], bool(plan.hover[0]) if plan.hover is not None else True)
    return {"total_s": float(np.sum(times)), **stats(times)}


def other_formulations(n: int, options: SolverOptions) -> dict:
    """Multi-waypoint (two goals), terrain fit (12 points, 4 segments) and contour, H = 15."""
    vehicle = VehicleModel.from_params(SETS["identical"], MilpParams())
    plane = VehicleModel.from_params(SETS["identical"], MilpParams(), axes=2)
    rng = np.random.default_rng(7)
    times: dict[str, list[float]] = {"multi_waypoint": [], "terrain_fit": [], "contour": []}
    statuses: dict[str, dict[str, int]] = {k: {} for k in times}
    for x0, goal in instances(n, 3):
        second = goal + np.array([*rng.uniform(-300, 300, 2), 0.0])
        jobs = [("multi_waypoint", build_multi_waypoint(
            MultiWaypoint(vehicle, x0, np.array([goal, second]), margin_h_ft=5, margin_z_ft=5),
            Settings(horizon=15)))]
        w = np.linspace(0, 1200, 12)
        z = np.cumsum(rng.uniform(-25, 25, 12)) + 500
        t0 = time.perf_counter()
        fit = build_terrain_fit(TerrainFit(w, z, 4))
        r = solve_model(fit.model, options)
        times["terrain_fit"].append(time.perf_counter() - t0)
        statuses["terrain_fit"][r.status.value] = statuses["terrain_fit"].get(r.status.value, 0) + 1
        zf = fitted_profile(fit, r.x)[0] if r.x is not None else z
        s0 = np.array([0.0, zf[0] + 150, rng.uniform(0, 60), 0, 0, 0])
        jobs.append(("contour", build_contour(Contour(plane, s0, np.array([600.0, zf[6] + 150]), w,
                                                      zf, 150, 20, 10), Settings(horizon=15))))
        for name, f in jobs:
            t0 = time.perf_counter()
            plan = extract(f, solve_model(f.model, options))
            times[name].append(time.perf_counter() - t0 + f.build_time_s)
            statuses[name][plan.status.value] = statuses[name].get(plan.status.value, 0) + 1
    return {k: {**stats(v), "statuses": statuses[k]} for k, v in times.items()}


def exactness(n: int, horizon: int = 10) -> dict:
    """Fast vs as-written optima where the slacks are in the optimum (start beyond the limits).

    Single-goal and two-waypoint (speed bound below the start speed) from starts
    at 1.1-1.5x the speed limits, contour from a too-fast start in the plane, and
    terrain fits of 12-20 points with 1 ft spacings and 500 ft cliffs. The
    as-written model is solved to a 1e-9 relative gap with a 120 s limit; the
    figure is the largest relative difference of the objectives (0 = exact).
    """
    rng = np.random.default_rng(11)
    opts = SolverOptions("scip", time_limit_s=120.0, relative_gap=1e-9, absolute_gap=1e-6)
    out: dict[str, dict] = {}
    models = {"single_goal": [], "two_waypoint": [], "contour": [], "terrain_fit": []}
    for name, vp in (("identical", SETS["identical"]), ("distinct", SETS["distinct"])):
        vehicle = VehicleModel.from_params(vp, MilpParams())
        for x0, goal in instances(n, 5):
            x0 = x0.copy()
            heading = rng.uniform(0, 2 * np.pi)
            x0[3:5] = vehicle.max_speed_h_fps * rng.uniform(1.1, 1.5) * np.array(
                [np.cos(heading), np.sin(heading)])
            x0[5] = vehicle.max_speed_z_fps * rng.uniform(1.1, 1.5) * rng.choice([-1, 1])
            p = SingleGoal(vehicle, x0, goal)
            models["single_goal"].append((f"{name}", lambda fast, p=p: build_single_goal(
                p, Settings(horizon=horizon, fast=fast))))
            mw = MultiWaypoint(vehicle, x0, np.array([goal, goal + [200.0, -150.0, 0.0]]),
                               max_speed_h_fps=0.6 * vehicle.max_speed_h_fps,
                               margin_h_ft=5, margin_z_ft=5)
            models["two_waypoint"].append((name, lambda fast, mw=mw: build_multi_waypoint(
                mw, Settings(horizon=horizon, fast=fast))))
    plane = VehicleModel.from_params(SETS["identical"], MilpParams(), axes=2)
    for _ in range(n):
        w = np.linspace(0, 1200, 12)
        z = np.cumsum(rng.uniform(-25, 25, 12)) + 500
        s0 = np.array([0.0, z[0] + 150, plane.max_speed_h_fps * rng.uniform(1.1, 1.5), 0, 0, 0])
        c = Contour(plane, s0, np.array([600.0, z[6] + 150]), w, z,
                    150, 20, 10, max_speed_h_fps=0.6 * plane.max_speed_h_fps)
        models["contour"].append(("identical", lambda fast, c=c: build_contour(
            c, Settings(horizon=horizon, fast=fast))))
        k = int(rng.integers(12, 21))
        dw = np.where(rng.random(k - 1) < 0.4, 1.0, rng.uniform(1, 200, k - 1))
        zt = np.cumsum(rng.normal(0, 20, k) + np.where(rng.random(k) < 0.3,
                                                       rng.choice([-500.0, 500.0], k), 0.0))
        tf = TerrainFit(np.r_[0.0, np.cumsum(dw)], zt, 4)
        models["terrain_fit"].append(("cliffs", lambda fast, tf=tf: build_terrain_fit(
            tf, Settings(fast=fast))))
    for kind, jobs in models.items():
        diffs, t_fast, t_written, statuses = [], [], [], {}
        for _, build in jobs:
            res = {}
            for fast in (True, False):
                f = build(fast)
                t0 = time.perf_counter()
                r = solve_model(f.model, opts)
                (t_fast if fast else t_written).append(time.perf_counter() - t0)
                res[fast] = r.objective / f.scale if r.objective is not None else None
                key = f"{'fast' if fast else 'as_written'}:{r.status.value}"
                statuses[key] = statuses.get(key, 0) + 1
            if res[True] is not None and res[False] is not None:
                diffs.append((res[True] - res[False]) / max(1.0, abs(res[False])))
        out[kind] = {"n": len(jobs), "statuses": statuses,
                     "max_rel_objective_diff": float(np.max(np.abs(diffs))) if diffs else None,
                     "fast": stats(t_fast), "as_written": stats(t_written)}
        print(kind, {k: out[kind][k] for k in ("statuses", "max_rel_objective_diff")}, flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--instances", type=int, default=30)
    ap.add_argument("--quick", action="store_true", help="H = 15 only, 10 instances")
    ap.add_argument("--exactness-only", action="store_true",
                    help="only the fast vs as-written optima, merged into planner.json")
    ap.add_argument("--formulations-only", action="store_true",
                    help="only the multi-waypoint, terrain-fit and contour figures, merged "
                         "into an existing planner.json")
    args = ap.parse_args(argv)
    if args.exactness_only:
        path = args.out / "planner.json"
        result = json.loads(path.read_text()) if path.exists() else {}
        result["exactness"] = exactness(args.instances)
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=2, default=float))
        return 0
    if args.formulations_only:
        path = args.out / "planner.json"
        result = json.loads(path.read_text()) if path.exists() else {}
        result["other_formulations"] = {
            solver: other_formulations(args.instances, SolverOptions(solver, time_limit_s=10.0))
            for solver in ("scip", "highs")}
        path.write_text(json.dumps(result, indent=2, default=float))
        print(json.dumps(result["other_formulations"], indent=1))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    n = 10 if args.quick else args.instances
    insts = instances(n)
    horizons = (15,) if args.quick else (10, 15, 20)
    result: dict = {"instances": n, "single_goal": {}, "closed_loop": {}}
    for set_name, vp in SETS.items():
        vehicle = VehicleModel.from_params(vp, MilpParams())
        limit = 10.0 if set_name == "identical" else 3.0
        for h in horizons:
            key = f"{set_name}/H{h}"
            result["single_goal"][key] = {
                "scip_fast": run_set(vehicle, insts, h, True, SolverOptions("scip", time_limit_s=limit)),
                "highs_fast": run_set(vehicle, insts, h, True, SolverOptions("highs", time_limit_s=limit)),
            }
            print(key, {k: round(v["p95_s"], 3) for k, v in result["single_goal"][key].items()},
                  flush=True)
        # as written (K = 10,000 everywhere, both modes, default relative gap 1e-4, as the
        # baseline was measured), on the first 10 instances at H = 15, for the ratio
        sub = insts[:10]
        written = run_set(vehicle, sub, 15, False, SolverOptions("scip", time_limit_s=10.0,
                                                                 relative_gap=1e-4, absolute_gap=0))
        fast = run_set(vehicle, sub, 15, True, SolverOptions("scip", time_limit_s=10.0))
        result["single_goal"][f"{set_name}/H15/as_written_vs_fast"] = {
            "as_written": written, "fast": fast,
            "ratio_median": fast["median_s"] / written["median_s"],
            "objective_fast_minus_written": [a - b for a, b in zip(fast["objectives"],
                                                                    written["objectives"])]}
        print(set_name, "fast/as-written median ratio",
              round(fast["median_s"] / written["median_s"], 4), flush=True)
    for set_name, vp in SETS.items():
        vehicle = VehicleModel.from_params(vp, MilpParams())
        for warm in (False, True):
            result["closed_loop"][f"{set_name}/{'warm' if warm else 'cold'}"] = \
                closed_loop(vehicle, 120, warm)
    identical = VehicleModel.from_params(SETS["identical"], MilpParams())
    for seed in range(3):             # interleaved: cold then warm on the same route
        for warm in (False, True):
            result["closed_loop"][f"two_waypoint/{seed}/{'warm' if warm else 'cold'}"] = \
                closed_loop_two_waypoint(identical, seed, warm)
    result["other_formulations"] = {
        solver: other_formulations(n, SolverOptions(solver, time_limit_s=10.0))
        for solver in ("scip", "highs")}
    result["exactness"] = exactness(n)
    print(json.dumps(result["closed_loop"], indent=1))
    path = args.out / "planner.json"
    path.write_text(json.dumps(result, indent=2, default=float))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
