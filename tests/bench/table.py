"""Write the current speed table into ``docs/benchmarks.md`` from ``bench-results/speed.json``.

Usage: python tests/bench/table.py [--results DIR] [--doc FILE]

``make bench`` runs it last: the table between the page's ``<!-- speed-table -->`` markers is
replaced by the figures of the last run, with the machine they were measured on.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BEGIN, END = "<!-- speed-table:begin -->", "<!-- speed-table:end -->"
FLIGHT_NAMES = {"city_block": "city block", "jacksboro": "Jacksboro (real DTED, all types)",
                "jacksboro_route_34km": "34 km terrain route (types 2/7/5/4)"}


def _met(ok: bool | None) -> str:
    return "" if ok is None else "met" if ok else "**missed**"


def rows(r: dict) -> list[str]:
    out = ["| figure | min | median | target | |", "|---|---|---|---|---|"]
    for label, f in r.get("fly", {}).items():
        rtf, wall = f["real_time_factor"], f["process_wall_s"]
        out.append(f"| `ctgplan fly`, {FLIGHT_NAMES.get(label, label)}: real-time factor "
                   f"({f['mission_time_s']:.0f} s flown) | {max(rtf['runs']):.1f}x ({wall['min']:.1f} s) | "
                   f"{rtf['median']:.1f}x | >= {f['target_real_time_factor']:.0f}x | {_met(f['target_met'])} |")
        if "target_peak_mb" in f:
            out.append(f"| the same, peak memory | {f['peak_rss_mb']['min']:.0f} MB | "
                       f"{f['peak_rss_mb']['median']:.0f} MB | <= {f['target_peak_mb']:.0f} MB | "
                       f"{_met(f['target_peak_met'])} |")
    for name, s in r.get("single_goal", {}).items():
        statuses = ", ".join(f"{k} {v}" for k, v in s["statuses"].items())
        out.append(f"| single goal H = {s['horizon']}, {name} hover/cruise limits: p95 of build + "
                   f"solve ({statuses}) | | {s['median_s']:.3f} s (p95 {s['p95_s']:.3f} s) | "
                   f"p95 <= {s['target_p95_s']} s, all optimal | {_met(s['target_met'])} |")
    c = r.get("ctg_20000ft")
    if c:
        out.append(f"| CTG map, 20,000 ft square at 50 ft, 20 layers ({c.get('nodes', 0):,} nodes), fresh "
                   f"process | {c['map_wall_s']['min']:.2f} s, {c['peak_rss_mb']['min']:.0f} MB | "
                   f"{c['map_wall_s']['median']:.2f} s | <= 3 s, <= 1 GB | {_met(c.get('target_met'))} |")
    h = r.get("help")
    if h:
        out.append(f"| `ctgplan --help` | {h['min']:.2f} s | {h['median']:.2f} s | <= 0.3 s | "
                   f"{_met(h.get('target_met'))} |")
    m = r.get("machine", {})
    out += ["", f"Measured {m.get('date', '?')} on {m.get('machine', '?')}, {m.get('cpus', '?')} CPUs, "
                f"Python {m.get('python', '?')}, OR-Tools {m.get('ortools', '?')}, numpy {m.get('numpy', '?')}, "
                f"scipy {m.get('scipy', '?')} (`tests/bench/speed.py`, `bench-results/speed.json`)."]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=ROOT / "bench-results")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = ap.parse_args(argv)
    result = json.loads((args.results / "speed.json").read_text())
    text = args.doc.read_text()
    block = "\n".join([BEGIN, *rows(result), END])
    new, n = re.subn(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    if n != 1:
        print(f"{args.doc}: no {BEGIN} ... {END} block", file=sys.stderr)
        return 1
    args.doc.write_text(new)
    print(f"wrote the speed table into {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
