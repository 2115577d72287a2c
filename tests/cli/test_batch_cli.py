"""``ctgplan batch``: local pool and Dask give the same runs; gates, JUnit, resume after a kill."""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
SHORT = [str(EXAMPLES / m) for m in ("u_trap.yaml", "city_block.yaml", "city_block_over.yaml")]
runner = CliRunner()
SAME = ("outcome", "mission_time_s", "arrivals", "solves", "solve_status", "fallbacks",
        "incursions", "min_clearance", "legs", "planning_steps")


def _batch(out: Path, *args: str):
    r = runner.invoke(app, ["batch", *args, "--out", str(out), "--no-report"])
    s = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return r, s


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The local batch, once per test run: under pytest-xdist the first worker that needs
    it runs it holding a lock, the others read its files (the flights are deterministic).
    Tests that write into a batch's folder work on a copy."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    out, done = root / "batch-local", root / "batch-local.result.json"
    with open(root / "batch-local.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)                  # released when the file closes
        if not done.exists():
            r, _ = _batch(out, *SHORT, "--seeds", "2", "--jobs", "2")
            done.write_text(json.dumps({"exit_code": r.exit_code, "output": r.output}))
    r = SimpleNamespace(**json.loads(done.read_text()))
    s = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return out, r, s


def test_batch_of_examples_times_seeds_completes(local):
    out, r, s = local
    assert r.exit_code == 0, r.output
    assert [x["run"] for x in s["runs"]] == [f"{Path(m).stem}-s{k}" for m in SHORT for k in range(2)]
    assert all(x["summary"]["outcome"] == "completed" for x in s["runs"])
    for x in s["runs"]:
        assert (out / x["run"] / "run.mcap").exists() and (out / x["run"] / "summary.json").exists()
    csv = (out / "summary.csv").read_text().splitlines()
    assert len(csv) == 1 + 6 and csv[0].startswith("run,mission,seed")
    suite = ET.parse(out / "junit.xml").getroot()
    assert suite.get("tests") == "6" and suite.get("failures") == "0"


def test_dask_local_cluster_gives_the_same_summaries(local, tmp_path):
    pytest.importorskip("distributed")
    _, _, s_local = local
    # two of the local batch's missions and seeds, on a Dask cluster: the same flights
    r, s = _batch(tmp_path / "dask", *SHORT[:2], "--seeds", "2", "--jobs", "2", "--scheduler", "local")
    assert r.exit_code == 0, r.output
    by_run = {a["run"]: a for a in s_local["runs"]}
    assert [b["run"] for b in s["runs"]] == [f"{Path(m).stem}-s{k}" for m in SHORT[:2] for k in range(2)]
    for b in s["runs"]:
        a = by_run[b["run"]]
        assert {k: a["summary"][k] for k in SAME} == {k: b["summary"][k] for k in SAME}


def test_a_failing_gate_exits_6_and_names_the_run_in_junit(local, tmp_path):
    out = tmp_path / "gated"
    shutil.copytree(local[0], out)            # its finished u_trap-s0 is taken up, not flown
    gates = tmp_path / "gates.yaml"
    gates.write_text("max_incursions: 0\nsolve_time_max_s: 0.000001\nmax_step_latency_s: 0.000001\n"
                     "max_fallbacks: 1000\n")
    r = runner.invoke(app, ["batch", SHORT[0], "--seeds", "1", "--out", str(out), "--gate",
                            str(gates), "--no-report"])
    assert r.exit_code == 6
    assert "u_trap-s0: gate solve_time_max_s failed" in r.stderr
    assert "u_trap-s0: gate max_step_latency_s failed" in r.stderr
    failed = {f["gate"] for f in json.loads((out / "summary.json").read_text())["failures"]}
    assert failed == {"solve_time_max_s", "max_step_latency_s"}
    case = ET.parse(out / "junit.xml").getroot().find("testcase")
    assert case.get("name") == "u_trap-s0"
    assert case.find("failure").get("message").startswith("u_trap-s0: gate solve_time_max_s failed")
    bad = tmp_path / "bad.yaml"
    bad.write_text("max_incursion: 0\n")
    r = runner.invoke(app, ["batch", SHORT[0], "--out", str(out), "--gate", str(bad)])
    assert r.exit_code == 2 and "unknown gate 'max_incursion'" in r.stderr


def test_the_batch_report_by_default_compares_the_runs_and_links_each_folder(local, tmp_path):
    out = tmp_path / "reported"
    shutil.copytree(local[0], out)            # its finished runs are taken up, not flown
    r = runner.invoke(app, ["batch", *SHORT, "--seeds", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    page = (out / "report" / "index.html").read_text()
    runs = [x["run"] for x in json.loads((out / "summary.json").read_text())["runs"]]
    links = re.findall(r'<a href="([^"]+)">', page)
    assert {f"../{run}/run.mcap" for run in runs} | {f"../{run}/summary.json" for run in runs} <= set(links)
    assert all((out / "report" / href).resolve().is_file() for href in links)
    # one comparison, no per-run sections, no plots' JavaScript: a light page
    assert page.count("<h2>") == 1 and "Bokeh" not in page and len(page) < 50_000
    assert len(json.loads((out / "report" / "summaries.json").read_text())) == len(runs)


def test_a_killed_run_is_a_failure_and_a_rerun_completes_only_what_was_missing(tmp_path):
    out = tmp_path / "b"
    r, s = _batch(out, SHORT[0], SHORT[1], "--timeout-s", "1.5")
    assert r.exit_code == 6
    outcomes = {x["run"]: x["summary"]["outcome"] for x in s["runs"]}
    assert set(outcomes.values()) == {"timeout"}
    assert "completion_required" in r.stderr
    r, s = _batch(out, SHORT[0], "--timeout-s", "600")      # u_trap now finishes
    assert r.exit_code == 0
    first = (out / "u_trap-s0" / "summary.json").stat().st_mtime
    r, s = _batch(out, SHORT[0], SHORT[1], "--timeout-s", "600")
    assert r.exit_code == 0
    rows = {x["run"]: x for x in s["runs"]}
    assert rows["u_trap-s0"].get("resumed") and not rows["city_block-s0"].get("resumed")
    assert (out / "u_trap-s0" / "summary.json").stat().st_mtime == first
    assert all(x["summary"]["outcome"] == "completed" for x in s["runs"])


def test_parameter_sets_multiply_the_runs(tmp_path):
    r, s = _batch(tmp_path / "sets", SHORT[0], "--set", "h10:milp.horizon_steps=10",
                  "--set", "h15:milp.horizon_steps=15")
    assert r.exit_code == 0, r.output
    assert [x["run"] for x in s["runs"]] == ["u_trap-s0-h10", "u_trap-s0-h15"]
    from ctgplan.reports.log.reader import read_log
    for name, h in (("u_trap-s0-h10", 10), ("u_trap-s0-h15", 15)):
        log = read_log(tmp_path / "sets" / name / "run.mcap")
        assert json.loads(log.attachments["params.json"])["milp"]["horizon_steps"] == h


def test_limit_and_time_ratio_gates_read_the_summaries():
    from ctgplan.reports.commands.batch import check_gates
    ok = {"outcome": "completed", "max_limit_ratio": 1.0, "max_time_ratio": 1.6}
    over = {"outcome": "completed", "max_limit_ratio": 2.41, "max_time_ratio": 1.7}
    rows = [{"run": "a", "summary": ok}, {"run": "b", "summary": over}]
    fails = check_gates(rows, {"max_limit_ratio": 1.05, "max_time_ratio": 1.65}, None)
    assert [(f["run"], f["gate"], f["value"]) for f in fails] == [
        ("b", "max_limit_ratio", 2.41), ("b", "max_time_ratio", 1.7)]


def test_the_clearance_gate_reads_the_least_3d_clearance_per_class(tmp_path):
    from ctgplan.missions.errors import InputError
    from ctgplan.reports.commands.batch import check_gates, load_gates

    def summary(b, z, t):
        return {"outcome": "completed", "clearance": {"buildings": {"min_ft": b},
                                                      "no_fly_zones": {"min_ft": z},
                                                      "terrain": {"min_ft": t}}}
    rows = [{"run": "a", "summary": summary(21.0, None, 40.0)},
            {"run": "b", "summary": summary(17.5, 12.0, 28.0)}]
    (tmp_path / "one.yaml").write_text("min_clearance_ft: 18\n")
    (tmp_path / "per.yaml").write_text("min_clearance_ft: {buildings: 20, terrain: 30}\n")
    one, per = load_gates(tmp_path / "one.yaml"), load_gates(tmp_path / "per.yaml")
    assert one["min_clearance_ft"] == {"buildings": 18.0, "no_fly_zones": 18.0}
    assert [(f["run"], f["gate"], f["value"]) for f in check_gates(rows, one, None)] == [
        ("b", "min_clearance_ft.buildings", 17.5), ("b", "min_clearance_ft.no_fly_zones", 12.0)]
    assert [(f["run"], f["gate"], f["value"]) for f in check_gates(rows, per, None)] == [
        ("b", "min_clearance_ft.buildings", 17.5), ("b", "min_clearance_ft.terrain", 28.0)]
    for bad, message in (("{roofs: 3}", "min_clearance_ft.roofs: unknown class"),
                         ("-1", "min_clearance_ft: a clearance in ft >= 0, not -1"),
                         ("{terrain: yes}", "min_clearance_ft.terrain: a clearance in ft >= 0")):
        (tmp_path / "bad.yaml").write_text(f"min_clearance_ft: {bad}\n")
        with pytest.raises(InputError, match=message):
            load_gates(tmp_path / "bad.yaml")


def _segfault(mission: str, folder: str, options) -> tuple[int, str]:
    import faulthandler

    faulthandler._sigsegv()          # a solver crashing in C, as OR-Tools' HiGHS hints once did
    return 0, ""


def _fly_with_typed_options(mission: str, folder: str, options) -> tuple[int, str]:
    # the worker gets the options as a typed FlyOptions, not as command-line strings
    from ctgplan.reports.commands.fly import FlyOptions

    assert isinstance(options, FlyOptions) and options.overrides == ("simulation.max_sim_s=2",)
    from ctgplan.cli.batch import fly_run

    return fly_run(mission, folder, options)


def test_a_crashing_run_is_recorded_and_the_batch_goes_on(tmp_path):
    from ctgplan.reports.commands.batch import RunSpec, execute

    spec = RunSpec(SHORT[0], 0, ("simulation.max_sim_s=2",))
    crashed = execute(spec, str(tmp_path), 60.0, _segfault)
    assert crashed["exit_code"] == -11 and crashed["summary"]["outcome"] == "error"
    assert "signal SIGSEGV" in crashed["summary"]["reason"]
    flown = execute(spec, str(tmp_path), 60.0, _fly_with_typed_options)
    assert flown["exit_code"] == 5 and flown["summary"]["outcome"] == "timed_out"
    assert flown["summary"]["mission_time_s"] == 2.0


def test_the_workers_preload_modules_that_exist():
    # the forkserver ignores a preload it cannot import: the start-up saving would vanish
    import importlib

    from ctgplan.reports.commands import batch

    for name in batch._PRELOAD:
        importlib.import_module(name)
