"""The layout of one planning step: the path from the CLI to the solver, the big-M rows
written once, every row block named by its thesis equation."""

from __future__ import annotations

import subprocess
import sys
import traceback
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ctgplan.planner.milp import blocks
from ctgplan.planner.milp.blocks import BigM, add_indicator_rows
from ctgplan.planner.milp.contour import Contour, build_contour
from ctgplan.planner.milp.formulation import Settings
from ctgplan.planner.milp.lp import ModelBuilder
from ctgplan.planner.milp.multi_waypoint import MultiWaypoint, build_multi_waypoint
from ctgplan.planner.milp.single_goal import SingleGoal, build_single_goal
from ctgplan.planner.milp.terrain_fit import TerrainFit, build_terrain_fit
from ctgplan.planner.vehicle import VehicleModel

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "missions" / "examples"


def _vehicle(axes: int = 3) -> VehicleModel:
    from ctgplan.missions.params import PARAMETER_SETS

    p = PARAMETER_SETS["renegade"]
    return VehicleModel.from_params(p.vehicle, p.milp, axes=axes)


def test_an_indicator_row_holds_when_its_binary_says_so_and_is_relaxed_otherwise():
    # x <= 1 + M (1 - b_on) + M b_off, x in [0, 10]: M = 9 is the least that relaxes it
    mb = ModelBuilder()
    x = mb.var("x", 1, 0.0, 10.0)
    on, off = mb.binary("on", 1), mb.binary("off", 1)
    add_indicator_rows(mb, "row", x[:, None], np.ones((1, 1)), 1.0, BigM(mb, None), on=(on,),
                       off=(off,), eq="9.9")
    m = mb.freeze()
    assert m.row_hi[0] == pytest.approx(1.0 + 9.0 + 1e-6)

    def value(xv: float, b_on: float, b_off: float) -> list[str]:
        return m.violations(np.array([xv, b_on, b_off]))

    assert value(5.0, 1.0, 0.0) == ["row[0] (eq. 9.9)"]          # held: x <= 1 is violated
    assert value(1.0, 1.0, 0.0) == []
    assert value(10.0, 0.0, 0.0) == [] and value(10.0, 1.0, 1.0) == []   # relaxed either way
    # the thesis's constant K instead of the least M
    mb2 = ModelBuilder()
    y = mb2.var("y", 1, 0.0, 10.0)
    b = mb2.binary("b", 1)
    add_indicator_rows(mb2, "k", y[:, None], np.ones((1, 1)), 1.0, BigM(mb2, 1e4), on=(b,))
    assert mb2.freeze().row_hi[0] == 1.0 + 1e4


def _formulations():
    veh, veh2 = _vehicle(), _vehicle(2)
    x0 = np.zeros(9)
    s = Settings(horizon=6)
    yield build_single_goal(SingleGoal(veh, x0, np.array([300.0, 100.0, 20.0]), 60.0), s)
    yield build_multi_waypoint(MultiWaypoint(veh, x0, np.array([[100.0, 0, 0], [200.0, 50, 0]])), s)
    yield build_contour(Contour(veh2, np.zeros(6), np.array([400.0, 120.0]), np.array([0.0, 200, 400]),
                                np.array([0.0, 30, 20]), 100.0, 20.0, 20.0), s)
    yield build_terrain_fit(TerrainFit(np.array([0.0, 100, 200, 300]), np.array([0.0, 40, 10, 5]), 3), s)


@pytest.mark.parametrize("f", list(_formulations()), ids=lambda f: f.name)
def test_a_violated_row_names_its_thesis_equation(f):
    m = f.model
    bad = m.violations(np.zeros(m.n_vars) + 1e3)
    tagged = [b for b in bad if "(eq. " in b]
    assert tagged, bad[:5]
    # the named blocks carry the equation the code tags them with
    eqs = set(m.row_eqs.values())
    expected = {"single_goal": {"2.1", "2.10", "2.12", "2.13", "2.17", "2.18", "2.24", "2.29", "2.32"},
                "multi_waypoint": {"3.1", "3.4", "3.7", "3.8", "3.9", "3.10", "3.11", "3.13", "3.18"},
                # the fast build's incremental reference: one place on r(w), excess, shortage
                "contour": {"3.30", "3.31", "3.32", "3.33", "3.34", "3.40", "3.43", "3.44"},
                "terrain_fit": {"3.22", "3.23", "3.24", "3.25", "3.26", "3.27"}}[f.name]
    assert expected <= eqs, expected - eqs
    if f.name == "contour":         # as written: the thesis's location rows, every one
        c = Contour(_vehicle(2), np.zeros(6), np.array([400.0, 120.0]), np.array([0.0, 200, 400]),
                    np.array([0.0, 30, 20]), 100.0, 20.0, 20.0)
        written = set(build_contour(c, Settings(horizon=6, fast=False)).model.row_eqs.values())
        assert {f"3.{i}" for i in range(36, 47)} <= written


def test_the_equation_table_is_generated_from_the_code_and_covers_the_thesis():
    r = subprocess.run([sys.executable, str(ROOT / "tests" / "docs_equations.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    table = (ROOT / "docs" / "equations.md").read_text()
    tagged = sum(1 for line in table.splitlines() if line.startswith("| ") and "not a row" not in line
                 and line[2].isdigit())
    assert tagged >= 70
    assert "**missing**" not in table


def test_the_big_m_row_is_written_once():
    """Every big-M row goes through add_indicator_rows: no formulation writes one by hand."""
    import inspect

    from ctgplan.planner.milp import baseline, contour, multi_waypoint, terrain_fit

    for mod in (blocks, contour, multi_waypoint, baseline, terrain_fit):
        src = inspect.getsource(mod)
        if mod is blocks:
            src = src.replace(inspect.getsource(blocks.add_indicator_rows), "")
        # the hand-written form stacked the binary column next to M: "m[:, None]]"
        assert "m[:, None]]" not in src and "[:, None]], np.hstack" not in src, mod.__name__


def test_one_step_from_the_cli_to_the_solver_crosses_at_most_8_files_without_reentry(
        tmp_path, monkeypatch):
    from ctgplan.cli.app import app
    from ctgplan.planner import task_solver
    from ctgplan.planner.milp import single_goal

    stacks: list[list[str]] = []
    real = single_goal.solve_model

    def spy(*args, **kwargs):
        stacks.append([f.filename for f in traceback.extract_stack()
                       if str(ROOT) in f.filename and "site-packages" not in f.filename
                       and "/tests/" not in f.filename])
        return real(*args, **kwargs)

    monkeypatch.setattr(single_goal, "solve_model", spy)
    monkeypatch.setattr(task_solver, "solve_model", spy)
    result = CliRunner().invoke(app, ["-q", "fly", str(EXAMPLES / "city_block.yaml"), "--out",
                                      str(tmp_path / "o"), "--set", "simulation.max_sim_s=3"])
    assert result.exit_code == 5, result.output       # timed out, as asked: 3 steps
    assert len(stacks) >= 3
    for stack in stacks:
        files = [str(Path(f).relative_to(ROOT)) for f in stack]
        runs = [f for i, f in enumerate(files) if i == 0 or files[i - 1] != f]
        assert len(set(files)) <= 8, files
        assert len(runs) == len(set(runs)), f"a module re-entered: {runs}"
        assert runs[0] == "cli/fly.py" and runs[-1] == "planner/milp/single_goal.py", runs


def test_no_formulation_builds_its_own_model_preamble():
    import inspect

    from ctgplan.planner.milp import contour, multi_waypoint, single_goal

    for mod in (single_goal, multi_waypoint, contour):
        src = inspect.getsource(mod)
        assert "start_build(" in src and "finish_build(" in src
        assert "ModelBuilder()" not in src and "arrival_weights(" not in src, mod.__name__


def test_the_loop_names_state_indices_instead_of_magic_slices():
    import re

    magic = re.compile(r"\[(?::, ?)?[3-8]:[3-9]\]|\b(?:x|xp|state0|nxt)\[[3-8]\]")
    for path in sorted((ROOT / "planner").glob("*.py")):
        if path.name == "vehicle.py":            # where the names are defined
            continue
        hits = [line for line in path.read_text().splitlines() if magic.search(line)]
        assert not hits, (path.name, hits)
