"""Same flights before and after a refactor: compare the examples' deterministic topics.

Usage:
    python tests/bench/same_flights.py fly DIR [--only NAME ...]   # fly every example into DIR/NAME
    python tests/bench/same_flights.py compare BEFORE AFTER         # exit 1 on any difference

``fly`` flies each example mission of ``missions/examples`` (seed 0) and keeps its
``run.mcap``; ``compare`` reads two such folders and compares, topic by topic,
every message of the topics that do not hold wall-clock times
(``reports/log/topics.py`` ``DETERMINISTIC_TOPICS``). It prints the first differing message of
each topic and its differing keys, so a change of behaviour is found at once.
Run ``fly`` on the commit before a refactor and on the one after it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ctgplan.reports.commands.fly import FlyOptions, fly_mission
from ctgplan.reports.log import topics as lt
from ctgplan.reports.log.reader import read_log

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
# Variants that reach the paths the examples do not: gusts, forced solver failures (fallbacks).
VARIANTS = {"u_trap_windy_faults": ("u_trap.yaml", """
planner:
  simulation: {wind_speed_fps: 15, wind_from_deg: 250, gust_fps: 6, gust_tau_s: 4,
               fail_solves_at_s: [10, 11, 12]}
""")}


def fly_all(out: Path, only: list[str]) -> None:
    missions = {m.stem: m for m in sorted(EXAMPLES.glob("*.yaml"))}
    out.mkdir(parents=True, exist_ok=True)
    for name, (base, extra) in VARIANTS.items():
        path = out / f"{name}.yaml"           # the bases fly over flat ground: no terrain path
        path.write_text((EXAMPLES / base).read_text() + extra)
        missions[name] = path
    for name, mission in missions.items():
        if only and name not in only:
            continue
        s = fly_mission(mission, out / name, FlyOptions(overwrite=True))
        print(f"{name}: {s['outcome']}, {s['mission_time_s']:.1f} s", flush=True)


def _diff_keys(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys = sorted(set(a) | set(b))
        return [k for key in keys for k in _diff_keys(a.get(key), b.get(key), f"{prefix}{key}.")]
    return [] if a == b else [prefix.rstrip(".") or "(value)"]


def compare(before: Path, after: Path) -> int:
    differ = 0
    names = sorted(p.name for p in before.iterdir() if (p / "run.mcap").is_file())
    if not names:
        print(f"{before}: no flights", file=sys.stderr)
        return 2
    for name in names:
        la, lb = read_log(before / name / "run.mcap"), read_log(after / name / "run.mcap")
        for topic in lt.DETERMINISTIC_TOPICS:
            ma, mb = la.messages(topic), lb.messages(topic)
            if ma == mb:
                continue
            differ += 1
            first = next((i for i, (x, y) in enumerate(zip(ma, mb)) if x != y), min(len(ma), len(mb)))
            keys = _diff_keys(ma[first], mb[first]) if first < min(len(ma), len(mb)) else ["(count)"]
            print(f"{name} {topic}: {len(ma)} vs {len(mb)} messages, first difference at "
                  f"#{first}: {', '.join(keys[:8])}")
        print(f"{name}: compared {len(lt.DETERMINISTIC_TOPICS)} topics", flush=True)
    print("same flights" if not differ else f"{differ} topic(s) differ")
    return 1 if differ else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fly")
    f.add_argument("out", type=Path)
    f.add_argument("--only", nargs="*", default=[])
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    args = ap.parse_args()
    if args.cmd == "fly":
        fly_all(args.out, args.only)
    else:
        sys.exit(compare(args.before, args.after))


if __name__ == "__main__":
    main()
