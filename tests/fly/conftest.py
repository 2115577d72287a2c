"""Flights of the example missions, flown once per test session through the CLI."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.reports.log_reader import RunData, read_log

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
        return np.concatenate([np.array(m["states"]) for m in self.log.messages("/ctgplan/state")])

    def times(self) -> np.ndarray:
        return np.concatenate([np.array(m["t_s"]) for m in self.log.messages("/ctgplan/state")])

    def phases(self) -> np.ndarray:
        return np.concatenate([[m["phase"]] * len(m["t_s"]) for m in self.log.messages("/ctgplan/state")])

    def transitions(self, kind: str) -> list[dict]:
        return [m for m in self.log.messages("/ctgplan/transition") if m["transition"]["kind"] == kind]


def fly(out: Path, mission: str, *args: str) -> Flight:
    result = runner.invoke(app, ["fly", str(EXAMPLES / mission), "--out", str(out), *args])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    log = read_log(out / "run.mcap") if (out / "run.mcap").exists() else None
    return Flight(result.exit_code, result.output + (result.stderr or ""), out, summary, log)


@pytest.fixture(scope="session")
def flown(tmp_path_factory):
    """``flown("city_block.yaml")``: the example flown with seed 0 (cached for the session)."""
    cache: dict[str, Flight] = {}

    def get(mission: str) -> Flight:
        if mission not in cache:
            cache[mission] = fly(tmp_path_factory.mktemp(Path(mission).stem), mission)
        return cache[mission]

    return get
