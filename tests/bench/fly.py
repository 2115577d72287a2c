"""Closed-loop benchmarks: real-time factor of whole missions (``make bench``).

Usage: python tests/bench/fly.py [--out DIR] [--repeat N]

Flies each mission ``--repeat`` times (seed 0) and writes ``fly.json``:
simulated mission time, wall time of the flight loop (mission loaded and
terrain read beforehand, log written as in ``ctgplan fly``), real-time factor,
and the per-step planning time (build + solve, median / p95 / max).
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from ctgplan.reports.commands.fly import FlyOptions, fly_mission

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
MISSIONS = {"city_block": "city_block.yaml", "jacksboro (real DEM)": "jacksboro.yaml"}
TARGET_RTF = {"city_block": 50.0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    results = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
               "python": platform.python_version(), "missions": {}}
    for label, name in MISSIONS.items():
        runs = []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                s = fly_mission(EXAMPLES / name, Path(tmp), FlyOptions(overwrite=True))
                total = time.perf_counter() - t0
            runs.append({"mission_time_s": s["mission_time_s"], "wall_time_s": s["wall_time_s"],
                         "total_wall_s": total, "real_time_factor": s["real_time_factor"],
                         "solve_time_s": s["solve_time_s"], "outcome": s["outcome"]})
        rtf = [r["real_time_factor"] for r in runs]
        entry = {"runs": runs, "real_time_factor_median": float(np.median(rtf))}
        if label in TARGET_RTF:
            entry["target_real_time_factor"] = TARGET_RTF[label]
            entry["target_met"] = bool(np.median(rtf) >= TARGET_RTF[label])
        results["missions"][label] = entry
        print(f"{label}: mission {runs[0]['mission_time_s']:.0f} s, real-time factor "
              f"median {np.median(rtf):.1f} (runs {', '.join(f'{r:.1f}' for r in rtf)})", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fly.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
