"""Clearance kept in 3-D: the accounting from the truth samples, exit 7 on a breach, and
random cities nobody tuned for, checked from the log independently of the monitor."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
import yaml
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions.citygen import prism_distance_ft, random_city
from ctgplan.reports.analysis.clearance import Required, account, breach_line
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import read_log

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()
CITY_SEEDS = range(20)
LIMIT_RATIO = 1.05


def test_the_accounting_of_a_hand_made_track():
    # 10 Hz for 4 s: 25 ft from a building, then 1 s at 19 ft (shallow), then 0.5 s at 15 ft
    t = np.round(np.arange(0.0, 4.0, 0.1), 1)
    b = np.full(len(t), 25.0)
    b[(t >= 1.0) & (t < 2.0)] = 19.0
    b[(t >= 3.0) & (t < 3.5)] = 15.0
    x = np.zeros((len(t), 9))
    x[:, 0] = np.arange(len(t))
    clear = {"building_ft": b, "zone_ft": np.full(len(t), np.inf), "terrain_ft": np.full(len(t), 12.0)}
    near_ground = t < 0.5          # take-off: its low samples are not en-route terrain
    acc = account(t, x, clear, near_ground, Required(20.0, 20.0, 12.0, 2.0))
    bl = acc["buildings"]
    assert bl["min_ft"] == 15.0 and bl["required_ft"] == 20.0
    assert bl["breaches"] == 2 and bl["deep_breaches"] == 1
    assert bl["breach_s"] == pytest.approx(1.5)
    assert bl["deepest_breach_ft"] == pytest.approx(5.0)
    first, deep = bl["intervals"]
    assert (first["from_s"], first["until_s"], first["deepest_ft"]) == (1.0, 1.9, pytest.approx(1.0))
    assert (deep["from_s"], deep["until_s"], deep["at_s"]) == (3.0, 3.4, 3.0)
    assert deep["position_ft"] == [30.0, 0.0, 0.0]
    assert acc["no_fly_zones"]["min_ft"] is None and acc["no_fly_zones"]["breaches"] == 0
    assert acc["terrain"]["breaches"] == 0 and acc["deep_breaches"] == 1
    assert breach_line(acc) == "clearance breached: buildings 5.0 ft deep below 20 ft for 1.5 s"


def test_required_clearances_come_from_the_parameters_and_the_lowest_waypoint():
    params = {"ctg": {"clearance_ft": 25.0, "terrain_clearance_ft": 30.0},
              "simulation": {"clearance_tolerance_ft": 3.0}}
    assert Required.from_params(params) == Required(25.0, 25.0, 30.0, 3.0)
    assert Required.from_params(params, 22.0) == Required(25.0, 25.0, 22.0, 3.0)
    assert Required.from_params({"ctg": {}}) is None and Required.from_params(None) is None


def test_a_flight_to_a_waypoint_inside_the_clearance_exits_7_and_says_so_last(tmp_path):
    # BASE's north face is at 1240 ft: a goal at 1250 ft is 10 ft from it (validate refuses it;
    # flown with --force the vehicle hovers there, 10 ft inside the 20 ft clearance)
    text = (EXAMPLES / "u_trap.yaml").read_text().replace(
        "north_ft: 1600, east_ft: 0, alt_ft: 60", "north_ft: 1250, east_ft: 0, alt_ft: 60")
    (tmp_path / "near.yaml").write_text(text)
    refused = runner.invoke(app, ["fly", str(tmp_path / "near.yaml"), "--out", str(tmp_path / "r")])
    assert refused.exit_code == 4 and "nearer than planner.ctg.clearance_ft" in refused.output
    r = runner.invoke(app, ["fly", str(tmp_path / "near.yaml"), "--out", str(tmp_path / "o"), "--force"])
    assert r.exit_code == 7, r.output
    assert r.stdout.strip().splitlines()[-1].startswith("  DEGRADED: clearance breached: buildings 10.")
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["clearance_breaches"] == 1
    bl = s["clearance"]["buildings"]
    assert 9.5 < 20.0 - bl["deepest_breach_ft"] < 10.5 and bl["breach_s"] > 1.0
    assert bl["intervals"][0]["position_ft"][0] > 1200.0
    # the report marks it on the plan view and the clearance plot
    rep = runner.invoke(app, ["report", str(tmp_path / "o"), "--out", str(tmp_path / "rep")])
    assert rep.exit_code == 0, rep.output
    page = (tmp_path / "rep" / "index.html").read_text()
    assert page.count("clearance breach") >= 2 and "BoxAnnotation" in page


def _flown_clearance(out: Path, doc: dict) -> tuple[float, np.ndarray]:
    log = read_log(out / "run.mcap")
    x = np.concatenate([rows(m) for m in log.messages("/ctgplan/state")])
    prisms = [(shapely.Polygon(b["outline_ft"], b.get("holes")), float(b["height_ft"]))
              for b in doc["buildings"]]
    return float(prism_distance_ft(prisms, x[:, :3]).min()), x


# cities whose flight breaks the clearance today, and why (strict: a fix makes the test fail)
KNOWN_BREACHES = {7: "momentum at a corner: the vehicle, 19 ft/s toward a roof's wall 9 ft away, "
                     "cannot stop within the free region the next step gives it (its rows are "
                     "soft; no region yet keeps a stop inside it from step to step): 5.5 ft deep"}


@pytest.mark.parametrize("seed", [pytest.param(s, marks=pytest.mark.xfail(reason=KNOWN_BREACHES[s],
                                                                          strict=True))
                                  if s in KNOWN_BREACHES else s for s in CITY_SEEDS])
def test_a_random_city_is_flown_keeping_the_clearance_in_3d(tmp_path, seed):
    doc = random_city(seed, "small")
    mission = tmp_path / f"city-{seed}.yaml"
    mission.write_text(yaml.safe_dump(doc))
    r = runner.invoke(app, ["fly", str(mission), "--out", str(tmp_path / "o")])
    if r.exit_code == 4:                     # refused before flight: with a reason
        assert "problems found before flight" in r.output and ": " in r.output.splitlines()[-1]
        return
    assert r.exit_code == 0, r.output
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["outcome"] == "completed" and s["incursions"] == 0
    assert s["limits"]["max_limit_ratio"] <= LIMIT_RATIO
    tolerance = doc.get("planner", {}).get("simulation", {}).get("clearance_tolerance_ft", 2.0)
    least, x = _flown_clearance(tmp_path / "o", doc)
    assert least >= 20.0 - tolerance, (seed, least)
    assert abs(least - s["clearance"]["buildings"]["min_ft"]) < 1e-6      # the monitor agrees
    assert x[:, 2].min() > 0.0


def test_the_generator_gives_cities_that_load(tmp_path):
    # generated cities load: two close cuts of a split block leave open ground there, never a
    # building of two corners (small seed 287 has such cuts)
    from ctgplan.missions.loader import parse_mission

    for size, seeds in (("small", range(270, 300)), ("medium", range(10))):
        for seed in seeds:
            parse_mission(yaml.safe_dump(random_city(seed, size)), file=tmp_path / f"{size}-{seed}.yaml",
                          base_dir=tmp_path)
