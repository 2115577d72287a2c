"""System identification round trip (thesis §4.3.1's test functions, §2.5's lags).

Truth lags of 0.7 s and 1.4 s (hover and cruise differing, per axis) with gusts
and sensor noise are flown by ``sysid test``, fitted by ``sysid fit`` within 3 %,
and the fitted file flies the city block; data that cannot support a fit says so.
"""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
import yaml

from ctgplan.cli.app import app
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import read_log

from .conftest import EXAMPLES, runner

TRUTH = {"tau_h_s": 0.7, "tau_h_cruise_s": 1.4, "tau_z_s": 1.4, "tau_z_cruise_s": 0.7}
SAME_MODES = {"tau_h_s": 0.7, "tau_h_cruise_s": 0.7, "tau_z_s": 1.4, "tau_z_cruise_s": 1.4}


def _test_flight(base, truth: dict):
    text = (EXAMPLES / "city_block.yaml").read_text() + (
        "\nplanner:\n  vehicle: " + yaml.safe_dump(truth, default_flow_style=True).strip()
        + "\n  simulation: {gust_fps: 3.0, wind_speed_fps: 8.0, wind_from_deg: 60}\n")
    mission = base / "truth.yaml"
    mission.write_text(text)
    r = runner.invoke(app, ["sysid", "test", str(mission), "--out", str(base / "test"), "--seed", "4"])
    assert r.exit_code == 0, r.output
    return base


@pytest.fixture(scope="module")
def test_flight(tmp_path_factory):
    return _test_flight(tmp_path_factory.mktemp("sysid"), TRUTH)


def _csv(base, noise_fps2: float, accel: bool = True, seed: int = 0):
    """The test flight as a CSV of time, commands and noisy measurements (a real log would be)."""
    log = read_log(base / "test" / "run.mcap")
    states = log.messages("/ctgplan/state")
    t = np.concatenate([m["t_s"] for m in states])
    x = np.concatenate([rows(m) for m in states])
    u = np.concatenate([np.tile(m["command_fps2"], (len(m["t_s"]), 1)) for m in states])
    rng = np.random.default_rng(seed)
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    head = ["t_s", "u_north_fps2", "u_east_fps2", "u_up_fps2", "v_north_fps", "v_east_fps", "v_up_fps"]
    w.writerow(head + (["a_north_fps2", "a_east_fps2", "a_up_fps2"] if accel else []))
    for k in range(len(t)):
        meas = list(x[k, 3:6]) + (list(x[k, 6:9] + rng.normal(0.0, noise_fps2, 3)) if accel else [])
        w.writerow([f"{t[k]:.2f}", *(f"{v:.5f}" for v in u[k]), *(f"{v:.5f}" for v in meas)])
    path = base / f"flight-{noise_fps2}-{accel}.csv"
    path.write_text(buf.getvalue())
    return path


def _fitted(path) -> dict:
    return yaml.safe_load(path.read_text())["vehicle"]


def test_noisy_measurements_of_a_gusty_flight_give_the_truth_lags_within_3_percent(test_flight, tmp_path):
    data = _csv(test_flight, noise_fps2=0.3)
    out = tmp_path / "vehicle.yaml"
    r = runner.invoke(app, ["sysid", "fit", str(data), "--out", str(out), "--report", str(tmp_path / "rep")])
    assert r.exit_code == 0, r.output
    got = _fitted(out)
    for key, want in TRUTH.items():
        assert got[key] == pytest.approx(want, rel=0.03), key
    assert "95 %" in r.output and "R2 h" in r.output
    assert (tmp_path / "rep" / "index.html").is_file() and (tmp_path / "rep" / "step_responses.png").is_file()


def test_the_log_itself_and_velocities_alone_fit_too(test_flight, tmp_path):
    log = test_flight / "test" / "run.mcap"
    r = runner.invoke(app, ["sysid", "fit", str(log), "--out", str(tmp_path / "a.yaml"), "--envelope"])
    assert r.exit_code == 0, r.output
    got = _fitted(tmp_path / "a.yaml")
    for key, want in TRUTH.items():
        assert got[key] == pytest.approx(want, rel=0.01), key
    # --envelope: what the flight reached, inside the vehicle's own limits
    x = np.concatenate([rows(m) for m in read_log(log).messages("/ctgplan/state")])
    assert got["max_speed_h_fps"] == pytest.approx(np.hypot(x[:, 3], x[:, 4]).max(), abs=1e-3)
    assert 0 < got["max_accel_h_hover_fps2"] <= 6.57 and got["min_speed_z_fps"] < 0 < got["max_speed_z_fps"]
    velocities = _csv(test_flight, 0.0, accel=False)
    r = runner.invoke(app, ["sysid", "fit", str(velocities), "--out", str(tmp_path / "v.yaml")])
    assert r.exit_code == 0, r.output
    for key, want in TRUTH.items():
        assert _fitted(tmp_path / "v.yaml")[key] == pytest.approx(want, rel=0.05), key


def test_the_fitted_file_flies_the_city_block(tmp_path):
    """A truth whose hover and cruise lags agree (0.7 s horizontally, 1.4 s vertically): the
    fit cannot tell the modes apart, writes one lag per axis, and the file flies. (Distinct
    fitted lags fly too, but the MILP with distinct mode dynamics is the slow case
    of the speed benchmark:
    78 s of wall time for the city block at H = 10, too slow for the suite.)"""
    base = _test_flight(tmp_path, SAME_MODES)
    out = tmp_path / "vehicle.yaml"
    r = runner.invoke(app, ["sysid", "fit", str(base / "test" / "run.mcap"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    got = _fitted(out)
    assert set(got) == {"tau_h_s", "tau_z_s"}
    assert got["tau_h_s"] == pytest.approx(0.7, rel=0.01) and got["tau_z_s"] == pytest.approx(1.4, rel=0.01)
    mission = tmp_path / "m.yaml"
    mission.write_text((EXAMPLES / "city_block.yaml").read_text().replace("vehicle: renegade",
                                                                           "vehicle: vehicle.yaml"))
    r = runner.invoke(app, ["fly", str(mission), "--out", str(tmp_path / "run"), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["outcome"] == "completed"
    flown = json.loads(read_log(tmp_path / "run" / "run.mcap").attachments["params.json"])["vehicle"]
    assert flown["tau_h_s"] == got["tau_h_s"] and flown["tau_z_s"] == got["tau_z_s"]
    # the same flight as a noisy CSV saved by Excel (a byte-order mark, CRLF): one lag per axis
    excel = tmp_path / "excel.csv"
    excel.write_bytes(b"\xef\xbb\xbf" + _csv(base, 0.3).read_text().replace("\n", "\r\n").encode())
    r = runner.invoke(app, ["sysid", "fit", str(excel), "--out", str(tmp_path / "v2.yaml")])
    assert r.exit_code == 0, r.output
    noisy = _fitted(tmp_path / "v2.yaml")
    assert set(noisy) == {"tau_h_s", "tau_z_s"} and all(type(v) is float for v in noisy.values())
    assert noisy["tau_h_s"] == pytest.approx(0.7, rel=0.05)


@pytest.mark.parametrize("rows, encoding, message", [
    ([f"{k * 0.1:.1f},1,0,0,0,0,0" for k in range(40)][::-1], "utf-8", "t_s must increase"),
    (["1.0,1,0,0,0,0,0"] * 40, "utf-8", "t_s must increase"),
    ([f"{k * 0.1:.1f},1,0,0,0,0,0" for k in range(3)], "utf-8", "too short"),
    ([f"{k * 0.1:.1f},nan,0,0,0,0,0" for k in range(40)], "utf-8", "not a finite number"),
    ([f"{k * 0.1:.1f},1,0,0,0,0,0" for k in range(40)] + ["# café"], "latin-1", "not UTF-8"),
])
def test_csvs_a_fit_cannot_use_are_one_line_and_exit_2(tmp_path, rows, encoding, message):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(("t_s,u_north_fps2,u_east_fps2,u_up_fps2,a_north_fps2,a_east_fps2,a_up_fps2\n"
                     + "\n".join(rows) + "\n").encode(encoding))
    r = runner.invoke(app, ["sysid", "fit", str(bad), "--out", str(tmp_path / "p.yaml")])
    assert r.exit_code == 2 and message in r.stderr, r.output
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "p.yaml").exists()


def test_data_that_cannot_support_a_fit_says_so_and_writes_nothing(tmp_path):
    bad = tmp_path / "hover.csv"
    t = np.arange(0, 30, 0.1)
    lines = ["t_s,u_north_fps2,u_east_fps2,u_up_fps2,a_north_fps2,a_east_fps2,a_up_fps2,"
             "v_north_fps,v_east_fps,v_up_fps"]
    lines += [f"{x:.1f},0,0,0,0,0,0,0,0,0" for x in t]
    bad.write_text("\n".join(lines) + "\n")
    r = runner.invoke(app, ["sysid", "fit", str(bad), "--out", str(tmp_path / "p.yaml")])
    assert r.exit_code == 2
    assert "cannot support the fit" in r.stderr and "too little excitation in hover" in r.stderr
    assert "samples in cruise" in r.stderr and not (tmp_path / "p.yaml").exists()
    short = tmp_path / "short.csv"
    short.write_text(lines[0] + "\n0,1,0,0,0,0,0,0,0,0\n")
    r = runner.invoke(app, ["sysid", "fit", str(short), "--out", str(tmp_path / "p.yaml")])
    assert r.exit_code == 2 and "too short" in r.stderr


def test_a_report_path_that_is_a_file_is_refused_before_the_fit_and_named_as_report(test_flight, tmp_path):
    (tmp_path / "x.txt").write_text("kept\n")
    out = tmp_path / "v.yaml"
    r = runner.invoke(app, ["sysid", "fit", str(test_flight / "test" / "run.mcap"), "--out", str(out),
                            "--report", str(tmp_path / "x.txt")])
    assert r.exit_code == 2 and "choose another --report" in r.stderr
    assert not out.exists() and (tmp_path / "x.txt").read_text() == "kept\n"
