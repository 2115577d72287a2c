"""Files and folders as an attacker (or an unlucky user) hands them: no write outside --out,
no corrupted or half-written outputs, one-line errors with exit 2."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.reports.commands.batch import plan_runs
from ctgplan.reports.files.outputs import locked_folder, slug
from ctgplan.reports.log.reader import read_log

from ..signals import signal_at

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
DTED = EXAMPLES / "terrain" / "jacksboro_n36_w085.dt1"
runner = CliRunner()


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


# a small mission on the Jacksboro DTED tile; TERRAIN is the file reference under test
MINI = """name: "../../../../etc/x"
origin: {lat: 36.58, lon: -84.17}
terrain: {file: TERRAIN}
start: {lat: 36.5800, lon: -84.1700, alt_ft: 200, alt_ref: agl}
waypoints:
  - {name: "../W/1", type: 3, lat: 36.5820, lon: -84.1700, alt_ft: 200, alt_ref: agl}
"""


def _fly_short(mission_text: str, where: Path, out: Path) -> None:
    where.mkdir(parents=True, exist_ok=True)
    m = where / "m.yaml"
    m.write_text(mission_text)
    r = runner.invoke(app, ["fly", str(m), "--out", str(out), "--max-sim-s", "5"])
    assert r.exit_code in (0, 5), r.output
    assert (out / "run.mcap").exists()


@pytest.mark.parametrize("ref", ["absolute", "dotdot", "odd"])
def test_a_log_naming_any_terrain_path_makes_report_write_only_under_its_out(tmp_path, monkeypatch,
                                                                             ref):
    # the attacker's machine: a DEM at a path of their choosing, a mission naming it
    attacker = tmp_path / "attacker"
    target = {"absolute": tmp_path / "victim" / "abs" / "x.dt1",
              "dotdot": attacker / "a" / ".." / ".." / "victim" / "rel" / "x.dt1",
              "odd": attacker / "a" / "dem; rm -rf ~ $(x) 'é'.dt1"}[ref]
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(DTED.read_bytes())
    name = {"absolute": str(target), "dotdot": "../../victim/rel/x.dt1",
            "odd": "dem; rm -rf ~ $(x) 'é'.dt1"}[ref]
    text = MINI.replace("TERRAIN", json.dumps(name))
    _fly_short(text, attacker / "a", tmp_path / "run")
    target.unlink()                               # the victim has no such file
    # the victim reports the log; private temporary folders go under tmp/sys
    sys_tmp = tmp_path / "sys"
    sys_tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(sys_tmp))
    before = _files(tmp_path)
    r = runner.invoke(app, ["report", str(tmp_path / "run"), "--out", str(tmp_path / "rep")])
    assert r.exit_code == 0, r.output
    new = _files(tmp_path) - before
    assert new and all((tmp_path / "rep") in p.parents for p in new), sorted(new)
    assert not target.exists() and _files(sys_tmp) == set()
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "could not be rebuilt" not in page and "is not attached" not in page   # terrain used


def test_waypoint_names_become_safe_unique_file_names(tmp_path, monkeypatch):
    text = (EXAMPLES / "u_trap.yaml").read_text()
    text = text.replace("name: GOAL", 'name: "../../../../X/GOAL"')
    text = text.replace("name: u-trap", 'name: "../../up/u"')
    m = tmp_path / "m.yaml"
    m.write_text(text)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    r = runner.invoke(app, ["ctg-map", str(m)])
    assert r.exit_code == 0, r.output
    made = _files(tmp_path) - {m}
    assert made and all(work / "out" in p.parents for p in made), sorted(made)
    assert {p.parent.name for p in made} == {"ctg-up-u-X-GOAL"}
    r = runner.invoke(app, ["fly", str(m), "--out", str(work / "run")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["report", str(work / "run"), "--out", str(work / "rep")])
    assert r.exit_code == 0, r.output
    assert (work / "rep" / "ctg_X-GOAL_t0_horizontal.png").exists()
    assert all(work in p.parents for p in _files(tmp_path) - {m})


def test_slugs_are_safe_and_unique():
    taken: set[str] = set()
    names = ["W1", "w1", "../..", "a/b", "a\\b", "", ".", "é", "a b", "W1"]
    out = [slug(n, taken) for n in names]
    assert len({o.lower() for o in out}) == len(out)
    assert all(o and "/" not in o and "\\" not in o and o not in (".", "..") for o in out)
    assert out[:2] == ["W1", "w1-2"] and out[4] == "a-b-2"


def test_batch_runs_of_missions_with_one_file_name_get_their_own_folders(tmp_path):
    a, b = tmp_path / "a" / "m.yaml", tmp_path / "b" / "m.yaml"
    specs = plan_runs([a, b], 2, [])
    names = [s.name for s in specs]
    assert len(set(names)) == 4 and all(n.startswith("m-") for n in names)
    assert names == [s.name for s in plan_runs([a, b], 2, [])]        # the same on a rerun
    assert [s.name for s in plan_runs([EXAMPLES / "u_trap.yaml"], 1, [("x/../y", ())])] == \
        ["u_trap-s0-x-..-y"]


def test_a_second_writer_is_refused_and_the_run_survives(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    first = subprocess.Popen([sys.executable, "-m", "ctgplan.cli", "fly",
                              str(EXAMPLES / "city_tour.yaml"), "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (out / "run.mcap.part").exists():
        time.sleep(0.05)
    assert (out / "run.mcap.part").exists()
    for args in ([], ["--overwrite"]):
        r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(out), *args])
        assert r.exit_code == 2, r.output
        assert "folder is locked" in r.output and "another ctgplan process" in r.output
        assert len(r.output.strip().splitlines()) == 1
    r = runner.invoke(app, ["report", str(out), "--out", str(out)])
    assert r.exit_code == 2 and "folder is locked" in r.output
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err.decode()
    s = json.loads((out / "summary.json").read_text())
    log = read_log(out / "run.mcap")
    assert not log.truncated and s["mission"] == "city-tour"
    assert log.outcome["t_s"] == s["mission_time_s"] and s["planning_steps"] == len(
        log.messages("/ctgplan/step"))


def test_overwrite_keeps_the_previous_run_until_the_new_one_is_complete(tmp_path):
    out = tmp_path / "out"
    r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block_over.yaml"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    old = {n: (out / n).read_bytes() for n in ("run.mcap", "summary.json")}
    # refused by the checks before flight: the previous run is untouched
    bad = tmp_path / "bad.yaml"
    bad.write_text((EXAMPLES / "u_trap.yaml").read_text().replace(
        "north_ft: 1600, east_ft: 0, alt_ft: 60", "north_ft: 1200, east_ft: 0, alt_ft: 60"))
    r = runner.invoke(app, ["fly", str(bad), "--out", str(out), "--overwrite"])
    assert r.exit_code == 4
    assert {n: (out / n).read_bytes() for n in old} == old
    # held by another writer: refused, untouched
    with locked_folder(out, "test"):
        r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(out),
                                "--overwrite"])
    assert r.exit_code == 2 and {n: (out / n).read_bytes() for n in old} == old
    # a complete new run replaces both files
    r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(out), "--overwrite"])
    assert r.exit_code == 0
    assert json.loads((out / "summary.json").read_text())["mission"] == "city-block"
    assert sorted(p.name for p in out.iterdir()) == ["run.mcap", "summary.json"]


def test_a_report_that_fails_half_way_leaves_nothing_and_the_next_one_is_not_refused(
        tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert runner.invoke(app, ["fly", str(EXAMPLES / "city_block_over.yaml"), "--out",
                               str(out)]).exit_code == 0
    import ctgplan.reports.drawing.report_html as rh

    def broken(v):
        raise RuntimeError("figure failed")
    monkeypatch.setattr(rh, "_summary_table", broken)
    r = runner.invoke(app, ["report", str(out), "--out", str(tmp_path / "rep")])
    assert r.exit_code == 1 and "internal error" in r.output
    assert sorted(p.name for p in (tmp_path / "rep").iterdir()) == []
    monkeypatch.undo()
    r = runner.invoke(app, ["report", str(out), "--out", str(tmp_path / "rep")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "rep" / "index.html").stat().st_size > 10_000


@pytest.mark.parametrize("case", ["out_is_a_file", "out_under_a_file", "negative_seed",
                                  "disk_full"])
def test_bad_outputs_and_options_are_one_line_exit_2_and_leave_nothing(tmp_path, monkeypatch, case):
    out = tmp_path / "out"
    args = ["fly", str(EXAMPLES / "city_block_over.yaml"), "--out", str(out)]
    if case == "out_is_a_file":
        out.write_text("x")
    elif case == "out_under_a_file":
        (tmp_path / "f").write_text("x")
        args[3] = str(tmp_path / "f" / "out")
    elif case == "negative_seed":
        args += ["--seed", "-1"]
    else:
        from ctgplan.reports.log import writer as log_writer

        def full(self, *a, **k):
            raise OSError(28, "No space left on device")
        monkeypatch.setattr(log_writer.RunLog, "write", full)
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert "internal error" not in r.output and "Traceback" not in r.output
    if case != "negative_seed":
        assert len(r.output.strip().splitlines()) == 1
    if case == "out_is_a_file":
        assert "is a file" in r.output and out.read_text() == "x"
    elif case == "out_under_a_file":
        assert str(tmp_path / "f") in r.output
    elif case == "negative_seed":
        assert "--seed" in r.output and not out.exists()
    else:
        assert "run.mcap.part" in r.output and "No space left on device" in r.output
        assert not (out / "run.mcap").exists() and not (out / "summary.json").exists()


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigterm_exits_143_with_the_log_and_summary_written(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "ctgplan.cli", "-v", "fly",
                             str(EXAMPLES / "city_tour.yaml"), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"), preexec_fn=_default_sigint)
    err = signal_at(proc, 3, signal.SIGTERM)
    assert proc.returncode == 143, err.decode()
    assert "terminated by SIGTERM" in err.decode()
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "interrupted" and s["reason"] == "interrupted by SIGTERM"
    assert read_log(out / "run.mcap").outcome["status"] == "interrupted"


def test_a_bad_terrain_file_is_one_line_without_library_chatter(tmp_path):
    (tmp_path / "bad.tif").write_text("not a raster")
    m = tmp_path / "m.yaml"
    m.write_text(MINI.replace("TERRAIN", "bad.tif"))
    proc = subprocess.run([sys.executable, "-m", "ctgplan.cli", "validate", str(m)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3, proc.stderr
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    assert len(lines) == 1 and "cannot read terrain" in lines[0], lines     # no rasterio INFO line


@pytest.mark.parametrize("args, text", [
    (["--set", "simulation.substep_s=1e-9"], "simulation.substep_s"),
    (["--set", "milp.step_s=1e-9"], "milp.step_s"),
    (["--set", "vehicle.max_speed_h_fps=1e308"], "vehicle.max_speed_h_fps"),
    (["--set", "simulation.substep_s=2"], "must not exceed milp.step_s"),
])
def test_values_without_physical_sense_are_refused_before_anything_runs(tmp_path, monkeypatch, args,
                                                                        text):
    from ctgplan.reports.commands import fly

    def ran(*a, **k):
        raise AssertionError("the checks before flight or the flight ran")

    monkeypatch.setattr(fly, "validate", ran)
    monkeypatch.setattr(fly, "Flight", ran)
    r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(tmp_path / "o"),
                            *args])
    assert r.exit_code == 2 and text in r.output, r.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("old, new", [
    ("north_ft: 1900, east_ft: 900", "north_ft: 1.0e+308, east_ft: 900"),
    ("length_ft: 500", "length_ft: 1.0e+300"),
    ("alt_ft: 24.6", "alt_ft: -1.0e+9"),
])
def test_positions_and_sizes_out_of_bounds_are_schema_errors(tmp_path, old, new):
    text = (EXAMPLES / "city_block.yaml").read_text()
    assert old in text
    m = tmp_path / "m.yaml"
    m.write_text(text.replace(old, new, 1))
    r = runner.invoke(app, ["validate", str(m)])
    assert r.exit_code == 2, r.output
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_a_report_of_files_that_are_not_logs_writes_nothing_and_the_next_one_is_not_refused(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_text("hello\n")
    out = tmp_path / "rep"
    r = runner.invoke(app, ["report", str(bad), "--out", str(out)])
    assert r.exit_code == 2 and "not an MCAP file" in r.output
    assert not (out / "index.html").exists()
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    r = runner.invoke(app, ["report", str(fifo), "--out", str(out)])
    assert r.exit_code == 2 and not (out / "index.html").exists()


def test_names_from_a_geojson_are_cleaned_where_they_are_printed(tmp_path):
    # a feature id with a newline (forging a line of output), a terminal escape and 1 MB
    d = 0.001
    ring = [[24.94, 60.17], [24.94 + 2 * d, 60.17], [24.94 + 2 * d, 60.17 + d], [24.94, 60.17 + d],
            [24.94, 60.17]]
    feats = [{"type": "Feature", "id": fid, "properties": {"height": 30},
              "geometry": {"type": "Polygon", "coordinates": [[[x + 0.01 * k, y] for x, y in ring]]}}
             for k, fid in enumerate(["A\nerror: forged line", "B\x1b[31mred", "C" * 1_000_000])]
    (tmp_path / "b.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    waypoints = "".join(f"  - {{name: W{k}, type: 1, north_ft: 180, east_ft: {110 + 1823 * k}, "
                        "alt_ft: 50, alt_ref: agl}\n" for k in range(3))
    (tmp_path / "m.yaml").write_text(
        "name: m\norigin: {lat: 60.17, lon: 24.94}\nterrain: {flat_alt_ft: 0}\nvehicle: renegade\n"
        "start: {north_ft: -500, east_ft: -500, alt_ft: 100, alt_ref: agl}\n"
        "obstacle_files: [{file: b.geojson, kind: buildings}]\nwaypoints:\n" + waypoints)
    r = runner.invoke(app, ["validate", str(tmp_path / "m.yaml")])
    assert r.exit_code == 4, r.output
    lines = r.output.strip().splitlines()
    inside = [x for x in lines if "inside building" in x]
    assert len(inside) == 3, r.output
    assert not any(x.startswith("error: forged") for x in lines)
    assert "\x1b" not in r.output and max(len(x) for x in lines) < 400
    assert "A?error: forged line" in inside[0] and "B?[31mred" in inside[1]
