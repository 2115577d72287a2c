"""Benchmark (``make bench``): polygon obstacles at city scale, written as JSON.

Usage: python tests/bench/city.py [--out DIR] [--repeat N]

- the Helsinki example (446 real OpenStreetMap polygons, courtyards and all):
  loading the mission (GeoJSON included), building the world, ``validate``
  (4 CTG maps and the checks), one CTG map over a window holding every building;
- a synthetic city of 500 non-convex polygon buildings (star-shaped, 7-11
  corners, some with courtyards) over a 6,000 ft square, CTG map of the whole
  square, at 2 and 8 layers;
- the monitor's clearances of 1,000 samples against each city (STRtree) and
  against the loop over every footprint it replaced (both in the same run).

Medians and minima of ``--repeat`` interleaved runs; the issue's target is a
map over a window with 500 buildings in under 1 s.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import shapely

from ctgplan.missions import load_mission
from ctgplan.missions.outlines import building_from_outline, make_outline
from ctgplan.missions.params import CtgParams, CtgProfile
from ctgplan.planner.monitor import clearances
from ctgplan.planner.validate import validate
from ctgplan.terrain.ctg import build_ctg_map
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment
from ctgplan.terrain.world import World

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"


def synthetic_city(n: int = 500, half_ft: float = 3000.0, seed: int = 1) -> Environment:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        cx, cy = rng.uniform(-half_ft, half_ft, 2)
        corners = int(rng.integers(7, 12))
        r = rng.uniform(25, 70, corners)
        a = rng.uniform(0, 2 * np.pi) + np.linspace(0, 2 * np.pi, corners, endpoint=False)
        ring = list(zip(cx + r * np.cos(a), cy + r * np.sin(a)))
        rings = [ring]
        if k % 5 == 0:
            h = 0.3 * r.min()
            rings.append([(cx + h * np.cos(t), cy + h * np.sin(t)) for t in np.linspace(0, 6, 6)])
        out.append(building_from_outline(f"b{k}", make_outline([rings]), float(rng.uniform(20, 300))))
    return Environment(FlatTerrain(0.0), tuple(out))


def loop_clearances(env: Environment, pts: np.ndarray) -> np.ndarray:
    """The monitor before the STRtree: every footprint against every sample."""
    pp = shapely.points(pts[:, :2])
    best = np.full(len(pts), np.inf)
    for fp, top in zip(env.footprints, env.tops_ft):
        h = shapely.distance(fp, pp)
        best = np.minimum(best, np.where(pts[:, 2] <= top, h, np.hypot(h, pts[:, 2] - top)))
    return best


def stats(runs: list[float]) -> dict:
    return {"median_s": statistics.median(runs), "min_s": min(runs), "runs_s": runs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    res: dict = {"machine": platform.machine(), "python": platform.python_version(),
                 "cpus": __import__("os").cpu_count(), "date": time.strftime("%Y-%m-%d")}
    path = EXAMPLES / "helsinki.yaml"
    load, world_s, check, ctg_city, synth2, synth8, mon_tree, mon_loop = ([] for _ in range(8))
    city = synthetic_city()
    prof = lambda layers: CtgProfile(spacing_ft=50.0, refine=2, n_layers=layers,  # noqa: E731
                                     margin_ft=100.0, vertical_margin_ft=100.0)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-3200, 3200, (1000, 2)), rng.uniform(0, 400, 1000)])
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        m = load_mission(path)
        load.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        w = World.from_mission(m)
        world_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        validate(w)
        check.append(time.perf_counter() - t0)
        b = np.array([fp.bounds for fp in w.env.footprints])
        a_ft, b_ft = [b[:, 0].min(), b[:, 1].min(), 100.0], [b[:, 2].max(), b[:, 3].max(), 100.0]
        p = CtgParams(urban=prof(4), max_window_area_ft2=1e12, max_nodes=10**9)
        t0 = time.perf_counter()
        ctg = build_ctg_map(w.env, a_ft, b_ft, p)
        ctg_city.append(time.perf_counter() - t0)
        for layers, runs in ((2, synth2), (8, synth8)):
            fresh = Environment(city.terrain, city.buildings)           # no cached inflations
            p = CtgParams(urban=prof(layers), max_window_area_ft2=1e12, max_nodes=10**9)
            t0 = time.perf_counter()
            synth = build_ctg_map(fresh, [-3000, -3000, 150.0], [3000, 3000, 150.0], p)
            runs.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        c = clearances(city, pts)
        mon_tree.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = loop_clearances(city, pts)
        mon_loop.append(time.perf_counter() - t0)
        assert np.allclose(c.building_ft, ref)
    res["helsinki"] = {"buildings": len(m.buildings), "load_mission": stats(load),
                       "world": stats(world_s), "validate": stats(check),
                       "ctg_map_all_buildings": stats(ctg_city) | {"nodes": int(ctg.n_nodes),
                                                                  "window": list(ctg.decomposition.window.shape)}}
    res["synthetic_500"] = {"buildings": len(city.buildings),
                            "ctg_map_2_layers": stats(synth2),
                            "ctg_map_8_layers": stats(synth8) | {"nodes": int(synth.n_nodes)},
                            "monitor_1000_samples_strtree": stats(mon_tree),
                            "monitor_1000_samples_loop": stats(mon_loop)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "city.json").write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps({k: v for k, v in res.items()}, indent=1, default=str)[:3000])


if __name__ == "__main__":
    main()
