"""Flights of the example missions, flown once per test session through the CLI."""

from __future__ import annotations

import fcntl
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import RunData, read_log

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()


@dataclass
class Flight:
    exit_code: int
    output: str
    out: Path
    summary: dict
    log: RunData

    def states(self) -> np.ndarray:
        return np.concatenate([rows(m) for m in self.log.messages("/ctgplan/state")])

    def times(self) -> np.ndarray:
        return np.concatenate([np.array(m["t_s"]) for m in self.log.messages("/ctgplan/state")])

    def phases(self) -> np.ndarray:
        return np.concatenate([[m["phase"]] * len(m["t_s"]) for m in self.log.messages("/ctgplan/state")])

    def transitions(self, kind: str) -> list[dict]:
        return [m for m in self.log.messages("/ctgplan/transition") if m["transition"]["kind"] == kind]


def fly(out: Path, mission: str, *args: str) -> Flight:
    result = runner.invoke(app, ["fly", str(EXAMPLES / mission), "--out", str(out), *args])
    return _read(out, result.exit_code, result.output + (result.stderr or ""))


@pytest.fixture(scope="session")
def flown(tmp_path_factory):
    """``flown("city_block.yaml")``: the example flown with seed 0, once per test run.

    Under pytest-xdist the workers share one folder of flights: the first worker
    that needs a mission flies it holding that mission's lock, the others wait
    for it and read the same files (the flights are deterministic), so no
    flight is flown twice however the tests are distributed.
    """
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "flights"
    root.mkdir(exist_ok=True)
    cache: dict[str, Flight] = {}

    def get(mission: str) -> Flight:
        if mission not in cache:
            out = root / Path(mission).stem
            # result.json lives beside the run folder: the folder holds what fly wrote only
            done = root / f"{Path(mission).stem}.result.json"
            with open(root / f"{Path(mission).stem}.lock", "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)           # released when the file closes
                if done.exists():
                    r = json.loads(done.read_text())
                    cache[mission] = _read(out, r["exit_code"], r["output"])
                else:
                    f = fly(out, mission)
                    done.write_text(json.dumps({"exit_code": f.exit_code, "output": f.output}))
                    cache[mission] = f
        return cache[mission]

    return get


# The examples' flights, longest first (seconds on a 2-core VM): under
# pytest-xdist each worker flies its share of them before its first test of this folder,
# so that no worker sits waiting on another's lock for a long flight it needs too.
PREFLY = (("jacksboro.yaml", 45.0), ("juan_de_fuca.yaml", 40.0), ("helsinki.yaml", 20.0),
          ("city_tour.yaml", 8.0), ("city_block.yaml", 5.0), ("u_trap.yaml", 5.0),
          ("city_block_over.yaml", 5.0))


def prefly_share(worker: int, workers: int) -> list[str]:
    """The flights worker ``worker`` of ``workers`` flies first: longest to the least loaded."""
    load, share = [0.0] * workers, [[] for _ in range(workers)]
    for mission, seconds in PREFLY:
        k = load.index(min(load))
        load[k] += seconds
        share[k].append(mission)
    return share[worker]


PREFLY_MIN_TESTS = 100     # a whole run of this folder, not a few tests picked by hand


@pytest.fixture(scope="session", autouse=True)
def _prefly(flown, request):
    worker, workers = os.environ.get("PYTEST_XDIST_WORKER"), os.environ.get("PYTEST_XDIST_WORKER_COUNT")
    here = Path(__file__).parent
    picked = sum(1 for item in request.session.items if here in Path(item.path).parents)
    if worker and workers and int(workers) > 1 and picked >= PREFLY_MIN_TESTS:
        for mission in prefly_share(int(worker.removeprefix("gw")), int(workers)):
            flown(mission)


def _read(out: Path, exit_code: int, output: str) -> Flight:
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    log = read_log(out / "run.mcap") if (out / "run.mcap").exists() else None
    return Flight(exit_code, output, out, summary, log)
