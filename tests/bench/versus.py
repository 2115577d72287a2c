"""Two versions of ctgplan flying the same missions, interleaved (the before/after of a change).

Usage: python tests/bench/versus.py OLD_PYTHONPATH [--repeat N] [--out FILE] [mission ...]

``OLD_PYTHONPATH`` is a folder holding a ``ctgplan`` package of the other version
(for example a ``git worktree`` of an older commit with ``ctgplan/<sub>`` links to
its folders): it is put first on the path of every "old" run. Each run is a fresh
``python -m ctgplan.cli fly`` process; old and new alternate; min and median of the
process wall time and the real-time factor are written as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def fly(mission: Path, pythonpath: str | None) -> tuple[float, float]:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ctgplan.cli", "fly", str(mission), "--out", tmp,
                        "--overwrite"], env=env, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        sim = json.loads((Path(tmp) / "summary.json").read_text())["mission_time_s"]
    return wall, sim


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("missions", nargs="*", default=["city_block.yaml", "jacksboro.yaml"])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("bench-results/versus.json"))
    args = ap.parse_args()
    result = {}
    for name in args.missions:
        mission = ROOT / "missions" / "examples" / name
        runs: dict[str, list[tuple[float, float]]] = {"old": [], "new": []}
        for _ in range(args.repeat):
            for key, path in (("old", args.old), ("new", None)):
                runs[key].append(fly(mission, path))
        result[name] = {k: {"wall_s_min": min(w for w, _ in v),
                            "wall_s_median": statistics.median(w for w, _ in v),
                            "mission_time_s": v[0][1],
                            "real_time_factor_best": max(s / w for w, s in v)} for k, v in runs.items()}
        o, n = result[name]["old"], result[name]["new"]
        print(f"{name}: old {o['wall_s_min']:.1f} s (x{o['real_time_factor_best']:.1f}), new "
              f"{n['wall_s_min']:.1f} s (x{n['real_time_factor_best']:.1f}): "
              f"{n['wall_s_min'] / o['wall_s_min']:.2f}x the time", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
