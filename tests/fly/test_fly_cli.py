"""``ctgplan fly`` as a user and a CI pipeline run it: reproducibility, failures, signals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ctgplan.cli.app import app
from ctgplan.cli.exit_codes import ExitCode
from ctgplan.reports.log import topics as lt
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import read_log

from ..signals import signal_at
from .conftest import EXAMPLES, runner

WINDY = """
planner:
  simulation: {wind_speed_fps: 15, wind_from_deg: 250, gust_fps: 6, gust_tau_s: 4}
"""


def _mission(tmp_path: Path, base: str, extra: str, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text((EXAMPLES / base).read_text() + extra)
    return path


def _fly_file(out: Path, mission: Path, *args: str):
    result = runner.invoke(app, ["fly", str(mission), "--out", str(out), *args])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return result, summary, out


@pytest.fixture(scope="module")
def windy(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("windy")
    mission = _mission(tmp, "u_trap.yaml", WINDY)
    runs = {}
    for label, seed in (("a", 7), ("b", 7), ("c", 8)):
        runs[label] = _fly_file(tmp / label, mission, "--seed", str(seed))
    return runs


def test_same_seed_gives_the_same_flight_bit_for_bit(windy):
    (ra, sa, oa), (rb, sb, ob) = windy["a"], windy["b"]
    assert ra.exit_code == rb.exit_code == 0, ra.output
    la, lb = read_log(oa / "run.mcap"), read_log(ob / "run.mcap")
    for topic in lt.DETERMINISTIC_TOPICS:
        assert la.messages(topic) == lb.messages(topic), topic
    assert len(la.messages(lt.STATE)) > 30
    # the wall-clock measurements are on their own topic, and they do differ
    assert la.messages(lt.TIMING) != lb.messages(lt.TIMING)
    assert sa["mission_time_s"] == sb["mission_time_s"] and sa["arrivals"] == sb["arrivals"]


def test_another_seed_changes_the_gusts_and_the_flight(windy):
    la, lc = read_log(windy["a"][2] / "run.mcap"), read_log(windy["c"][2] / "run.mcap")
    wa = np.concatenate([np.column_stack([m["wind_north_fps"], m["wind_east_fps"]]) for m in la.messages(lt.STATE)])
    wc = np.concatenate([np.column_stack([m["wind_north_fps"], m["wind_east_fps"]]) for m in lc.messages(lt.STATE)])
    n = min(len(wa), len(wc))
    assert not np.allclose(wa[:n], wc[:n])
    # steady wind from 250 deg blows toward 70 deg: positive north and east components
    assert wa[:, 0].mean() > 0 and wa[:, 1].mean() > 0
    assert windy["c"][1]["outcome"] == "completed" and windy["c"][1]["incursions"] == 0


def test_forced_solver_failures_fall_back_and_the_run_goes_on(tmp_path):
    mission = _mission(tmp_path, "u_trap.yaml",
                       "\nplanner:\n  simulation: {fail_solves_at_s: [10, 11, 12]}\n")
    result, s, _ = _fly_file(tmp_path / "out", mission)
    assert result.exit_code == ExitCode.DEGRADED == 7, result.output   # completed, with fallbacks
    assert s["outcome"] == "completed" and s["fallbacks"] == 3
    assert s["fallback_steps"] == [10.0, 11.0, 12.0]
    log = read_log(tmp_path / "out" / "run.mcap")
    steps = {m["t_s"]: m for m in log.messages(lt.STEP)}
    for t in (10.0, 11.0, 12.0):
        assert steps[t]["fallback"] == "plan" and steps[t]["message"] == "injected solver failure"
    # the rest of the last good plan (solved at t = 9) is flown: its commands 1, 2, 3
    plan9 = steps[9.0]
    assert steps[10.0]["command_fps2"] != plan9["command_fps2"]


def test_too_many_failures_abort_with_exit_5(tmp_path):
    fails = ", ".join(str(t) for t in range(3, 30))
    mission = _mission(tmp_path, "u_trap.yaml", f"\nplanner:\n  simulation: {{fail_solves_at_s: [{fails}]}}\n")
    result, s, _ = _fly_file(tmp_path / "out", mission)
    assert result.exit_code == 5, result.output
    assert s["outcome"] == "aborted" and "5 planning failures in a row" in s["reason"]
    steps = read_log(tmp_path / "out" / "run.mcap").messages(lt.STEP)
    # 15 plan steps of the last good plan would be available: the abort comes first
    assert [m.get("fallback") for m in steps[-5:]] == ["plan"] * 5


def test_refuses_to_overwrite_without_the_flag(tmp_path, flown):
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.mcap").write_bytes(b"old")
    result = runner.invoke(app, ["fly", str(EXAMPLES / "u_trap.yaml"), "--out", str(out)])
    assert result.exit_code == 2
    assert "--overwrite" in result.stderr and (out / "run.mcap").read_bytes() == b"old"


def test_json_summary_and_options(tmp_path):
    result = runner.invoke(app, ["fly", str(EXAMPLES / "u_trap.yaml"), "--out", str(tmp_path),
                                 "--json", "--horizon", "10", "--max-sim-s", "20"])
    assert result.exit_code == 5                            # timed out
    s = json.loads(result.stdout)
    assert s["outcome"] == "timed_out" and s["mission_time_s"] == 20.0
    assert s == json.loads((tmp_path / "summary.json").read_text())
    log = read_log(tmp_path / "run.mcap")
    params = json.loads(log.attachments["params.json"])
    assert params["milp"]["horizon_steps"] == 10 and params["simulation"]["max_sim_s"] == 20.0
    assert log.attachments["mission.yaml"] == (EXAMPLES / "u_trap.yaml").read_bytes()
    assert all(len(m["plan"]["north_ft"]) == 11 for m in log.messages(lt.STEP))


def test_bad_mission_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nstart: {north_ft: 0, east_ft: 0, alt_ft: 10}\nwaypoints:\n"
                   "  - {name: A, type: 8, north_ft: 10, east_ft: 0, alt_ft: 10}\n")
    result = runner.invoke(app, ["fly", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "waypoints[0] (A)" in result.stderr and "type" in result.stderr
    assert not (tmp_path / "o" / "run.mcap").exists()


def test_help_has_examples():
    result = runner.invoke(app, ["fly", "--help"])
    assert result.exit_code == 0
    assert "ctgplan fly missions/examples/city_block.yaml" in result.output
    assert "--seed" in result.output and "--overwrite" in result.output


def _default_sigint() -> None:
    """In the child: SIGINT back to its default. A shell without job control starts its
    background jobs (and so this test run, and every child of it) with SIGINT ignored, and
    Python then keeps it ignored, as a background job should."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_run_leaves_a_readable_log_and_summary(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "ctgplan.cli", "-v", "fly",
                             str(EXAMPLES / "jacksboro.yaml"), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            preexec_fn=_default_sigint)
    part = out / "run.mcap.part"
    # flying: two 5 s chunks of the log flushed by the step at 12 s
    err = signal_at(proc, 12, signal.SIGINT)
    assert proc.returncode == 130, err.decode()
    assert not part.exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "interrupted" and s["reason"] == "interrupted by a signal"
    log = read_log(out / "run.mcap")
    assert not log.truncated and log.outcome["status"] == "interrupted"
    assert s["mission_time_s"] >= 12 and s["planning_steps"] == len(log.messages(lt.STEP)) >= 12


def test_model_mismatch_and_wind_still_reach_the_goal_safely(tmp_path):
    mission = _mission(tmp_path, "u_trap.yaml", "\nplanner:\n  simulation: {truth_tau_h_s: 1.2, "
                       "truth_tau_z_s: 1.2, wind_speed_fps: 10, wind_from_deg: 180, gust_fps: 3}\n")
    result, s, out = _fly_file(tmp_path / "out", mission, "--seed", "2")
    assert result.exit_code == 0, result.output
    assert s["outcome"] == "completed" and s["incursions"] == 0
    steps = read_log(out / "run.mcap").messages(lt.STEP)
    states = read_log(out / "run.mcap").messages(lt.STATE)
    # each step's prediction of the state at t + 1 s now misses the truth a little
    # (wind, and the planner's 1 s lags against the truth's): the closed loop corrects it
    err = [np.linalg.norm(rows(st)[-1, :6] - np.array(step["predicted"][:6]))
           for st, step in zip(states, steps)]
    assert max(err) > 0.05


def test_a_faster_true_lag_settles_in_hover_with_move_suppression(tmp_path):
    # the truth's command lag 0.8 s against the planner's 1 s: with the thesis's objective
    # (rate weight 0) the dead-beat re-centring on the goal overshoots into a limit cycle
    # that never comes to rest (measured: still cycling +/-4 ft at 400 s); the default
    # move suppression of hover arrivals settles it
    extra = "\nplanner:\n  simulation: {truth_tau_h_s: 0.8, truth_tau_z_s: 0.8}\n"
    mission = _mission(tmp_path, "city_block.yaml", extra)
    result, s, out = _fly_file(tmp_path / "default", mission, "--max-sim-s", "150")
    assert result.exit_code == 0, result.output
    assert s["outcome"] == "completed" and s["mission_time_s"] < 80
    # without move suppression the physical limits (hard accelerations, the truth's
    # envelope) still bring it to rest; how soon depends on which of equally good plans
    # SCIP returns (measured: 118 s with SCIP's primal heuristics, 64 s without)
    result, s, _ = _fly_file(tmp_path / "nosupp", mission, "--max-sim-s", "150",
                             "--set", "guidance.hover_input_rate_weight=0")
    assert result.exit_code == 0 and s["outcome"] == "completed"
    # the thesis's soft limits and model (no disturbance estimate), an unlimited truth and
    # no move suppression: the limit cycle (the estimate alone settles it, as it takes up
    # the lag mismatch's share of the one-step prediction error)
    result, s, _ = _fly_file(tmp_path / "thesis", mission, "--max-sim-s", "100",
                             "--set", "guidance.hover_input_rate_weight=0",
                             "--set", "milp.limits=thesis", "--set", "simulation.envelope=false",
                             "--set", "milp.disturbance_gain=0")
    assert result.exit_code == 5 and s["outcome"] == "timed_out"
    # the reason says where the mission stood: next to its last waypoint, not at rest
    assert s["reason"].startswith("simulated-time limit of 100 s reached on the leg to GOAL: ")
    assert "(at rest below 1.5 ft/s)" in s["reason"]
    last = read_log(tmp_path / "thesis" / "run.mcap").messages(lt.STATE)[-20:]
    speeds = [np.linalg.norm(rows(m)[-1, 3:6]) for m in last]
    assert min(speeds) > 1.5        # never at rest (guidance.rest_speed_fps)


def test_verbose_logs_each_step_decision_and_very_verbose_each_solve(tmp_path):
    mission = str(EXAMPLES / "u_trap.yaml")
    args = ["fly", mission, "--out", str(tmp_path / "o"), "--overwrite", "--set", "simulation.max_sim_s=3"]
    quiet = runner.invoke(app, args)
    assert quiet.exit_code == 5 and "ctgplan.fly" not in quiet.stderr
    v = runner.invoke(app, ["-v", *args])
    steps = [line for line in v.stderr.splitlines() if line.startswith("INFO ctgplan.fly: t=")
             and " go goal (" in line]
    assert len(steps) == 3, v.stderr                     # t = 0, 1, 2 s; the loop ends at 3 s
    assert all("optimal" in line and "bound" in line and "command (" in line for line in steps)
    assert "CTG map of GOAL" in v.stderr and "timed_out: simulated-time limit of 3 s" in v.stderr
    assert "DEBUG" not in v.stderr
    vv = runner.invoke(app, ["-vv", *args])
    solves = [line for line in vv.stderr.splitlines() if line.startswith("DEBUG ctgplan.fly:   single_goal")]
    assert len(solves) == 3 and all("rows" in line and "binary" in line for line in solves)


def test_a_loaded_cpu_gives_the_same_flight(tmp_path):
    # the same mission and seed flown alone and beside busy neighbours (two processes
    # spinning on both cores): every deterministic topic the same, no solve stopped by
    # the clock (the node limit, a work limit, is what ends a long solve)
    mission = EXAMPLES / "u_trap.yaml"
    ra, sa, _ = _fly_file(tmp_path / "alone", mission)
    burn = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        rb, sb, _ = _fly_file(tmp_path / "loaded", mission)
    finally:
        for p in burn:
            p.kill()
            p.wait()
    assert ra.exit_code == rb.exit_code == 0, rb.output
    assert sa["wall_limited_solves"] == sb["wall_limited_solves"] == 0
    la, lb = read_log(tmp_path / "alone" / "run.mcap"), read_log(tmp_path / "loaded" / "run.mcap")
    for topic in lt.DETERMINISTIC_TOPICS:
        assert la.messages(topic) == lb.messages(topic), topic
