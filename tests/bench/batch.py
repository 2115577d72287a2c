"""Batch throughput: runs per minute with 1 and 2 workers (``make bench``).

Usage: python tests/bench/batch.py [--out DIR]

Flies the three short examples x 2 seeds as one ``ctgplan batch`` with
``--jobs 1`` and ``--jobs 2`` and writes ``batch.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
MISSIONS = [str(EXAMPLES / m) for m in ("u_trap.yaml", "city_block.yaml", "city_block_over.yaml")]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    args = ap.parse_args()
    results = {"missions": [Path(m).name for m in MISSIONS], "seeds": 2, "workers": {}}
    for jobs in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "ctgplan.cli", "-q", "batch", *MISSIONS,
                            "--seeds", "2", "--jobs", str(jobs), "--out", tmp, "--no-report"],
                           check=True)
            wall = time.perf_counter() - t0
        runs = len(MISSIONS) * 2
        results["workers"][str(jobs)] = {"runs": runs, "wall_s": wall, "runs_per_minute": 60 * runs / wall}
        print(f"{jobs} worker(s): {runs} runs in {wall:.1f} s = {60 * runs / wall:.1f} runs/min", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "batch.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
