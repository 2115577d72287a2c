"""The speed table, every figure measured again (``make bench``): ``bench-results/speed.json``.

Usage: python tests/bench/speed.py [--out DIR] [--repeat N] [--quick] [--only ROW ...]

Rows (targets from the issue):

- ``fly/<mission>``: ``ctgplan fly`` as a user runs it (a fresh process each time,
  start-up and log included): real-time factor (simulated / wall) and peak RSS,
  min and median over the repeats;
- ``single_goal/<limits>``: the single-goal MILP at H = 15 on 30 seeded
  instances, p95 of build + solve, statuses;
- ``ctg_20000ft``: one CTG map over a 20,000 ft square window at 50 ft, 20
  layers, in a fresh process: wall time and peak RSS;
- ``help``: ``ctgplan --help``, min and median;
- ``levers``: A/B comparisons, interleaved in one run: SCIP's primal heuristics
  on/off on the models a flight records (city block, Jacksboro), and the first
  CTG map of a process with the compiled slot loop against the numpy one.

The machine is shared and noisy: every figure keeps min and median, and the
A/B rows alternate A and B per model.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
EXAMPLES = ROOT / "missions" / "examples"
sys.path.insert(0, str(HERE))

FLIGHTS = {  # label -> (mission, target real-time factor, target peak MB, repeats in --quick)
    "city_block": (EXAMPLES / "city_block.yaml", 50.0, None),
    "jacksboro": (EXAMPLES / "jacksboro.yaml", 35.0, None),
    "jacksboro_route_34km": (HERE / "missions" / "jacksboro_route.yaml", 20.0, 500.0),
}


def _exe() -> str:
    return str(Path(sys.executable).with_name("ctgplan"))


def run_measured(argv: list[str], cwd: Path | None = None) -> tuple[float, float, int]:
    """(wall s, peak RSS MB, exit code) of one child process (its own rusage, by wait4)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_maxrss / 1024.0, proc.returncode


def spread(xs: list[float]) -> dict:
    return {"min": float(min(xs)), "median": float(statistics.median(xs)), "runs": [float(x) for x in xs]}


def bench_flights(repeat: int, labels: list[str]) -> dict:
    out = {}
    for label in labels:
        mission, target_rtf, target_mb = FLIGHTS[label]
        walls, peaks, summary = [], [], {}
        n = repeat if label == "city_block" else max(1, repeat // 2) if label == "jacksboro" else 1
        for _ in range(n):
            with tempfile.TemporaryDirectory() as tmp:
                wall, peak, rc = run_measured([_exe(), "fly", str(mission), "--out", tmp, "--overwrite"])
                summary = json.loads((Path(tmp) / "summary.json").read_text()) if rc == 0 else {}
            walls.append(wall)
            peaks.append(peak)
        sim = float(summary.get("mission_time_s", np.nan))
        rtf = [sim / w for w in walls]
        out[label] = {"mission_time_s": sim, "outcome": summary.get("outcome"),
                      "process_wall_s": spread(walls), "real_time_factor": spread(rtf),
                      "loop_real_time_factor": summary.get("real_time_factor"),
                      "peak_rss_mb": spread(peaks), "target_real_time_factor": target_rtf,
                      "target_met": bool(max(rtf) >= target_rtf)}
        if target_mb is not None:
            out[label]["target_peak_mb"] = target_mb
            out[label]["target_peak_met"] = bool(min(peaks) <= target_mb)
        print(f"fly {label}: {sim:.0f} s simulated, x{statistics.median(rtf):.1f} real time "
              f"(best x{max(rtf):.1f}), peak {min(peaks):.0f} MB", flush=True)
    return out


def bench_single_goal(n: int) -> dict:
    from ctgplan.missions.params import MilpParams
    from ctgplan.planner.milp.solve import SolverOptions
    from ctgplan.planner.vehicle import VehicleModel
    from planner import SETS, instances, run_set

    out = {}
    insts = instances(n)
    for name, target in (("identical", 0.10), ("distinct", 0.30)):
        vehicle = VehicleModel.from_params(SETS[name], MilpParams())
        r = run_set(vehicle, insts, 15, True, SolverOptions("scip", time_limit_s=10.0))
        r.pop("objectives")
        out[name] = {**r, "horizon": 15, "target_p95_s": target,
                     "target_met": bool(r["p95_s"] <= target
                                        and r["statuses"].get("optimal", 0) == n)}
        print(f"single goal, {name} limits, H = 15: p95 {r['p95_s']:.3f} s, median "
              f"{r['median_s']:.3f} s, {r['statuses']}", flush=True)
    return out


_CTG_CHILD = """
import json, sys, time
sys.path.insert(0, {here!r})
from run import square_window
from ctgplan.terrain import graph
graph.IMPLICIT_MIN_NODES = {implicit!r}
from ctgplan.terrain.ctg import build_ctg_map
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment
p, a, b = square_window({side!r}, {layers!r})
t0 = time.perf_counter()
m = build_ctg_map(Environment(FlatTerrain(0.0)), a, b, p)
print(json.dumps({{"wall_s": time.perf_counter() - t0, "nodes": m.n_nodes, "arcs": m.n_arcs}}))
"""


def ctg_child(side_ft: float, layers: int, implicit: int) -> tuple[dict, float]:
    """One map in a fresh process: (its figures, peak RSS MB)."""
    code = _CTG_CHILD.format(here=str(HERE), side=side_ft, layers=layers, implicit=implicit)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    stdout = proc.stdout.read() if proc.stdout else ""
    _, _, usage = os.wait4(proc.pid, 0)
    return json.loads(stdout.strip().splitlines()[-1]), usage.ru_maxrss / 1024.0


def bench_ctg_search(repeat: int, side_ft: float = 20000.0, layers: int = 20) -> dict:
    """The 20,000 ft window searched with the arc matrix (csgraph) and without (implicit), A/B."""
    out: dict = {"matrix": {"wall": [], "peak": []}, "implicit": {"wall": [], "peak": []}}
    for _ in range(repeat):
        for key, limit in (("matrix", 10**12), ("implicit", 0)):
            info, peak = ctg_child(side_ft, layers, limit)
            out[key]["wall"].append(info["wall_s"])
            out[key]["peak"].append(peak)
    res = {k: {"map_wall_s": spread(v["wall"]), "peak_rss_mb": spread(v["peak"])} for k, v in out.items()}
    for k, v in res.items():
        print(f"CTG search {k}: {v['map_wall_s']['min']:.2f} s, peak {v['peak_rss_mb']['min']:.0f} MB",
              flush=True)
    return res


def bench_ctg_window(repeat: int, side_ft: float = 20000.0, layers: int = 20) -> dict:
    """The map with the default search (matrix-free from 1 M nodes), in fresh processes."""
    walls, peaks, info = [], [], {}
    for _ in range(repeat):
        info, peak = ctg_child(side_ft, layers, 1_000_000)
        walls.append(info["wall_s"])
        peaks.append(peak)
    out = {"side_ft": side_ft, "layers": layers, "spacing_ft": 50.0, "nodes": info["nodes"],
           "arcs": info["arcs"], "map_wall_s": spread(walls), "peak_rss_mb": spread(peaks),
           "target_s": 3.0, "target_mb": 1024.0,
           "target_met": bool(min(walls) <= 3.0 and min(peaks) <= 1024.0)}
    print(f"CTG map {side_ft:.0f} ft square, {layers} layers ({info['nodes']} nodes): "
          f"{min(walls):.2f} s, peak {min(peaks):.0f} MB", flush=True)
    return out


def bench_help(repeat: int) -> dict:
    walls = [run_measured([_exe(), "--help"])[0] for _ in range(repeat)]
    print(f"ctgplan --help: min {min(walls):.3f} s, median {statistics.median(walls):.3f} s", flush=True)
    return {**spread(walls), "target_s": 0.3, "target_met": bool(min(walls) <= 0.3)}


_SLOTS_CHILD = """
import json, sys, time
sys.path.insert(0, {here!r})
from run import square_window
from ctgplan.terrain import graph
from ctgplan.terrain.ctg import build_ctg_map
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment
graph.NUMPY_MAX_NODES = {limit!r}
t0 = time.perf_counter()
p, a, b = square_window({side!r}, {layers!r})
m = build_ctg_map(Environment(FlatTerrain(0.0)), a, b, p)
print(json.dumps({{"wall_s": time.perf_counter() - t0, "nodes": m.n_nodes}}))
"""


def bench_slot_loops(repeat: int) -> dict:
    """The first map of a process (imports included), numpy vs compiled slot loop, A/B."""
    out = {}
    for side, layers in ((3000.0, 6), (6000.0, 10), (9000.0, 10)):
        times: dict[str, list[float]] = {"numpy": [], "numba": []}
        nodes = 0
        for _ in range(repeat):
            for key, limit in (("numpy", 10**9), ("numba", 0)):
                code = _SLOTS_CHILD.format(here=str(HERE), limit=limit, side=side, layers=layers)
                res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                     check=True)
                info = json.loads(res.stdout.strip().splitlines()[-1])
                times[key].append(info["wall_s"])
                nodes = info["nodes"]
        out[f"{side:.0f}ft_{layers}_layers"] = {"nodes": nodes, **{k: spread(v) for k, v in times.items()}}
        print(f"first map, {nodes} nodes: numpy {min(times['numpy']):.2f} s, compiled "
              f"{min(times['numba']):.2f} s", flush=True)
    return out


def bench_recorded_levers(quick: bool) -> dict:
    """A/B on the models flights record: city block (every model), Jacksboro (every third)."""
    from recorded import ab, as_recorded, record, with_heuristics, without_scip_settings

    flights = {"city_block": record(EXAMPLES / "city_block.yaml", 1)}
    if not quick:
        flights["jacksboro"] = record(EXAMPLES / "jacksboro.yaml", 3)
    out: dict = {"primal_heuristics": {"a": "heuristics on", "b": "heuristics off", "missions": {}}}
    for name, models in flights.items():
        r = out["primal_heuristics"]["missions"][name] = ab(models, with_heuristics(True),
                                                           with_heuristics(False))
        for kind, v in r.items():
            print(f"heuristics off / on, {name} {kind} ({v['models']} models): "
                  f"x{v['ratio_b_over_a']:.2f} total, statuses {v['statuses']['b']}", flush=True)
    if "jacksboro" in flights:
        fits = [m for m in flights["jacksboro"] if m.formulation == "terrain_fit"]
        v = ab(fits, without_scip_settings, as_recorded)["terrain_fit"]
        out["terrain_fit_scip_settings"] = {"a": "SCIP defaults (root cuts, propagation, "
                                                 "conflicts)", "b": "scip_tuning.SCIP_SETTINGS", **v}
        print(f"terrain fit without root cuts, propagation, conflicts / with ({v['models']} "
              f"models): x{v['ratio_b_over_a']:.2f}, statuses {v['statuses']['b']}", flush=True)
        contours = [m for m in flights["jacksboro"] if m.formulation == "contour"]
        v = ab(contours, as_recorded, as_recorded, hints=(False, True))["contour"]
        v["hinted"] = sum(m.hint is not None for m in contours)
        out["contour_warm_start"] = {"a": "cold", "b": "warm start (last plan shifted, completed)", **v}
        print(f"contour warm start / cold, Jacksboro ({v['models']} models, {v['hinted']} "
              f"hinted): x{v['ratio_b_over_a']:.2f}, statuses {v['statuses']['b']}", flush=True)
    return out


def machine() -> dict:
    from importlib.metadata import version

    return {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "cpus": os.cpu_count(), "python": platform.python_version(),
            "ortools": version("ortools"), "numpy": version("numpy"), "scipy": version("scipy"),
            "date": time.strftime("%Y-%m-%d")}


ROWS = ("fly", "single_goal", "ctg_20000ft", "help", "levers")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="city block only, fewer repeats")
    ap.add_argument("--only", nargs="*", choices=ROWS, default=list(ROWS))
    args = ap.parse_args(argv)
    path = args.out / "speed.json"
    result = json.loads(path.read_text()) if path.exists() else {}
    result["machine"] = machine()
    if "fly" in args.only:
        labels = ["city_block"] if args.quick else list(FLIGHTS)
        result["fly"] = bench_flights(args.repeat, labels)
    if "single_goal" in args.only:
        result["single_goal"] = bench_single_goal(10 if args.quick else 30)
    if "ctg_20000ft" in args.only and not args.quick:
        result["ctg_20000ft"] = bench_ctg_window(max(1, args.repeat - 1))
    if "help" in args.only:
        result["help"] = bench_help(10)
    if "levers" in args.only:
        result["levers"] = {**bench_recorded_levers(args.quick),
                            "slot_loop_first_map": bench_slot_loops(args.repeat)}
        if not args.quick:
            result["levers"]["ctg_search_20000ft"] = bench_ctg_search(args.repeat)
    args.out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
