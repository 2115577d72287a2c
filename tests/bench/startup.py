"""Start-up time of the command line (``make bench``): ``ctgplan --help`` and ``fly --help``.

Usage: python tests/bench/startup.py [--out DIR] [--repeat N]

Runs each command ``--repeat`` times, interleaved, and writes ``startup.json``
(min and median wall time per command; target 0.3 s for ``--help``).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

COMMANDS = {"--help": ["--help"], "fly --help": ["fly", "--help"], "--version": ["--version"]}
TARGET_S = 0.3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("bench-results"))
    ap.add_argument("--repeat", type=int, default=10)
    args = ap.parse_args()
    exe = Path(sys.executable).with_name("ctgplan")
    times: dict[str, list[float]] = {k: [] for k in COMMANDS}
    for _ in range(args.repeat):
        for label, argv in COMMANDS.items():
            t0 = time.perf_counter()
            subprocess.run([str(exe), *argv], capture_output=True, check=True)
            times[label].append(time.perf_counter() - t0)
    result = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
              "python": platform.python_version(), "target_s": TARGET_S,
              "commands": {k: {"min_s": min(v), "median_s": statistics.median(v)} for k, v in times.items()}}
    for k, v in result["commands"].items():
        print(f"ctgplan {k}: min {v['min_s']:.3f} s, median {v['median_s']:.3f} s")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "startup.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
