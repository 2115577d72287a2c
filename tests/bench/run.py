"""Benchmarks (``make bench``): CTG map construction and search, written as JSON.

Usage: python tests/bench/run.py [--out DIR] [--repeat N] [--quick]

Times are wall-clock medians over ``--repeat`` runs on this machine; the JSON
records the machine, versions and every figure. Speed goals live here, not in
the test suite.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import platform
import statistics
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

from ctgplan.missions import load_mission
from ctgplan.missions.params import CtgParams, CtgProfile
from ctgplan.terrain.ctg import build_ctg_map
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment
from ctgplan.terrain.world import World

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"


def timed(fn, repeat: int) -> tuple[float, list[float], object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def square_window(side_ft: float, layers: int, refine: int = 2) -> tuple[CtgParams, list, list]:
    prof = CtgProfile(spacing_ft=50.0, refine=refine, n_layers=layers, margin_ft=0.0,
                      vertical_margin_ft=10.0 * layers)
    p = CtgParams(urban=prof, max_window_area_ft2=1e12, max_nodes=10**9)
    return p, [0.0, 0.0, 100.0], [side_ft, side_ft, 100.0]


def bench_window(side_ft: float, layers: int, repeat: int, env: Environment) -> dict:
    p, a, b = square_window(side_ft, layers)
    med, runs, ctg = timed(lambda: build_ctg_map(env, a, b, p), repeat)
    return {"side_ft": side_ft, "layers": layers, "coarse_spacing_ft": 50.0, "refine": 2,
            "nodes": int(ctg.n_nodes), "arcs": ctg.n_arcs, "median_s": med,
            "runs_s": runs, "obstacles": len(env.footprints)}


def python_dijkstra(graph, source: int) -> np.ndarray:
    """A plain-Python Dijkstra (heapq) on the same CSR graph, for the ratio."""
    indptr, indices, data = graph.indptr.tolist(), graph.indices.tolist(), graph.data.tolist()
    dist = [float("inf")] * (len(indptr) - 1)
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for k in range(indptr[u], indptr[u + 1]):
            v, nd = indices[k], d + data[k]
            if nd < dist[v]:
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return np.array(dist)


def bench_python_ratio(repeat: int) -> dict:
    p, a, b = square_window(5000.0, 10)
    ctg = build_ctg_map(Environment(FlatTerrain(0.0)), a, b, p)
    med_lib, _, _ = timed(lambda: build_ctg_map(Environment(FlatTerrain(0.0)), a, b, p), repeat)
    t0 = time.perf_counter()
    dist = python_dijkstra(ctg.graph, ctg.n_nodes)
    t_py = time.perf_counter() - t0
    assert np.allclose(dist[:-1], ctg.cost_s)
    return {"window": "5000 ft x 5000 ft, 50 ft, 10 layers", "python_dijkstra_s": t_py,
            "ctgplan_total_s": med_lib, "speedup": t_py / med_lib}


def bench_alternatives(repeat: int) -> dict:
    """Uniform 101 x 101 x 10 grid: csgraph (refine 1) vs scikit-image MCP vs scikit-fmm."""
    out = {}
    p, a, b = square_window(5000.0, 10, refine=1)
    env = Environment(FlatTerrain(0.0))
    out["csgraph_dijkstra_s"] = timed(lambda: build_ctg_map(env, a, b, p), repeat)[0]
    shape = (10, 101, 101)
    try:
        from skimage.graph import MCP_Geometric

        def mcp():
            m = MCP_Geometric(np.full(shape, 1 / 100.0), fully_connected=True,
                              sampling=(10.0, 50.0, 50.0))
            return m.find_costs([(0, 100, 100)])
        out["skimage_mcp_s"] = timed(mcp, repeat)[0]
    except ImportError:
        out["skimage_mcp_s"] = None
    try:
        import skfmm

        def fmm():
            phi = np.ones(shape)
            phi[0, 100, 100] = -1
            return skfmm.travel_time(phi, np.full(shape, 100.0), dx=(10.0, 50.0, 50.0))
        out["scikit_fmm_s"] = timed(fmm, repeat)[0]
    except ImportError:
        out["scikit_fmm_s"] = None
    return out


def bench_examples(repeat: int) -> dict:
    out = {}
    for mission_file, wp in (("city_block.yaml", "GOAL"), ("jacksboro.yaml", "W1"),
                             ("jacksboro.yaml", "W2")):
        world = World.from_mission(load_mission(EXAMPLES / mission_file))
        med, _, ctg = timed(lambda world=world, wp=wp: world.ctg_map(wp), repeat)
        out[f"{mission_file}:{wp}"] = {"median_s": med, "nodes": int(ctg.n_nodes),
                                       "arcs": ctg.n_arcs}
    return out


def machine() -> dict:
    return {"platform": platform.platform(), "python": sys.version.split()[0],
            "cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "versions": {p: version(p) for p in ("ctgplan", "numpy", "scipy", "shapely",
                                                 "rasterio", "pyproj")}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the 20,000 ft window")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    flat = Environment(FlatTerrain(0.0))
    result = {"machine": machine(), "ctg": {}}
    result["ctg"]["window_5000ft_10_layers"] = bench_window(5000.0, 10, args.repeat, flat)
    result["ctg"]["target_5000ft_s"] = 0.1
    if not args.quick:
        result["ctg"]["window_20000ft_20_layers"] = bench_window(20000.0, 20, max(1, args.repeat // 2), flat)
        result["ctg"]["target_20000ft_s"] = 3.0
    result["ctg"]["python_dijkstra"] = bench_python_ratio(args.repeat)
    result["ctg"]["alternatives_uniform_101x101x10"] = bench_alternatives(args.repeat)
    result["ctg"]["examples"] = bench_examples(args.repeat)
    path = args.out / "ctg.json"
    path.write_text(json.dumps(result, indent=2))
    print(json.dumps(result["ctg"], indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
