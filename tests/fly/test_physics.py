"""Flown physics: every example (and the city block in wind, gusts and a mismatched truth lag)
stays within the vehicle's limits, in its plans and in the flown truth, and no leg is faster
than its lower bound."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ctgplan.missions.loader import load_mission
from ctgplan.reports.analysis.limits import QUANTITIES, Limits, ratios
from ctgplan.reports.analysis.summary import track
from ctgplan.reports.log.messages import rows

from .conftest import EXAMPLES, fly

ALL = ["city_block.yaml", "city_block_over.yaml", "city_tour.yaml", "u_trap.yaml", "jacksboro.yaml",
       "juan_de_fuca.yaml", "helsinki.yaml"]
TOL = 1.05          # the 16-sided polygon: the MILP's norms are drawn inside the circle


def _limits(f) -> Limits:
    return Limits.from_params(json.loads(f.log.attachments["params.json"]))


def _check_limits(f, max_held_share: float = 0.06) -> None:
    lim = _limits(f)
    tr = track(f.log.topics)
    r = ratios(tr.x, lim, tr.wind)
    for q in QUANTITIES:
        assert r[q].max() <= TOL, f"flown {q}: {r[q].max():.3f} x its limit"
    for s in f.log.messages("/ctgplan/step"):
        if "plan" in s:
            rp = ratios(rows(s["plan"])[1:], lim)
            worst = max(float(v.max()) for v in rp.values())
            assert worst <= TOL, f"plan at t = {s['t_s']} s: {worst:.3f} x a limit"
    # the summary says the same, and the truth's envelope held the vehicle rarely (the plans
    # stay inside the limits; what is left is the truth's own lag or the wind). Which of
    # equally good plans SCIP returns moves this: city_block_over held 13 of 440 samples
    # (vertical acceleration) before SCIP's heuristics were turned off, 23 after, same 44 s
    # mission; hence 6 %, not 5 %
    lims = f.summary["limits"]
    assert f.summary["max_limit_ratio"] == pytest.approx(max(r[q].max() for q in QUANTITIES))
    n = len(track(f.log.topics).t)
    held = sum(v["samples"] for v in lims["envelope"].values())
    assert held <= max_held_share * n, f"envelope held {held} of {n} samples"
    for leg in f.summary["legs"]:
        assert leg["max_limit_ratio"] <= TOL


def test_the_airspeed_is_the_ground_velocity_less_the_wind():
    lim = Limits(100.0, -10.0, 10.0, 5.0, 5.0, -5.0, 5.0, 20.0)
    x = np.zeros((3, 9))
    x[:, 3:5] = [[80.0, 0.0], [80.0, 0.0], [0.0, 60.0]]
    wind = np.array([[-20.0, 0.0], [20.0, 0.0], [0.0, 0.0]])      # head, tail, calm
    r = ratios(x, lim, wind)
    assert r["speed_h"] == pytest.approx([0.8, 0.8, 0.6])
    assert r["speed_air_h"] == pytest.approx([1.0, 0.6, 0.6])
    assert ratios(x, lim)["speed_air_h"] == pytest.approx(r["speed_h"])   # no wind: ground


@pytest.mark.parametrize("mission", ALL)
def test_examples_fly_within_the_vehicle_limits(flown, mission):
    f = flown(mission)
    assert f.summary["outcome"] == "completed"
    _check_limits(f)


@pytest.mark.parametrize("mission", ALL)
def test_no_leg_is_faster_than_its_lower_bound(flown, mission):
    f = flown(mission)
    legs = f.summary["legs"]
    assert legs and all(leg["lower_bound_s"] is not None for leg in legs)
    for leg in legs:
        assert leg["time_ratio"] >= 1.0, leg
    assert f.summary["lower_bound_s"] == pytest.approx(sum(leg["free_entry_bound_s"] for leg in legs))
    assert all(leg["free_entry_bound_s"] <= leg["lower_bound_s"] for leg in legs)


@pytest.mark.parametrize("mission", ["city_block.yaml", "u_trap.yaml"])
def test_the_thesis_free_disc_flies_safely_and_slower(tmp_path, mission):
    # local_goal.rule = disc (the thesis's §2.4.1, the default before the sight
    # line's free region): the same flights, within the limits, 1.6-1.8x their bound
    f = fly(tmp_path / "d", mission, "--set", "local_goal.rule=disc")
    assert f.exit_code == 0, f.output
    assert f.summary["incursions"] == 0 and f.summary["outcome"] == "completed"
    assert all(leg["time_ratio"] > 1.5 for leg in f.summary["legs"]), f.summary["legs"]
    _check_limits(f)


def test_auto_local_goals_are_fast_in_calm_air_and_safe_in_wind(tmp_path):
    # auto: sight while the model predicts the truth (calm air: 49 s, 1.24 of the bound),
    # the free disc while the one-step prediction error exceeds 0.5 (wind, gusts and a
    # 0.8 s truth lag: sight alone flew into T1 there; auto 141 s, the disc 104 s)
    calm = fly(tmp_path / "c", "city_block.yaml", "--set", "local_goal.rule=auto")
    assert calm.exit_code == 0 and calm.summary["legs"][0]["time_ratio"] <= 1.3
    windy = fly(tmp_path / "w", "city_block.yaml", "--seed", "2", "--set", "local_goal.rule=auto",
                "--set", "simulation.wind_speed_fps=20", "--set", "simulation.wind_from_deg=60",
                "--set", "simulation.gust_fps=5", "--set", "simulation.truth_tau_h_s=0.8",
                "--set", "simulation.truth_tau_z_s=0.8")
    assert windy.exit_code == 0, windy.output
    assert windy.summary["incursions"] == 0 and windy.summary["outcome"] == "completed"
    _check_limits(windy, max_held_share=0.4)


def test_sight_with_its_corridor_is_safe_in_wind(tmp_path):
    # sight alone flew into T1 here (31 incursions): its plans swung wide of the sight line
    # to turn at speed, and the wind pushed them further; kept within the line's free
    # width (local_goal.corridor) the same flight completes without an incursion
    f = fly(tmp_path / "w", "city_block.yaml", "--seed", "2", "--set", "local_goal.rule=sight",
            "--set", "local_goal.corridor=true",
            "--set", "simulation.wind_speed_fps=20", "--set", "simulation.wind_from_deg=60",
            "--set", "simulation.gust_fps=5", "--set", "simulation.truth_tau_h_s=0.8",
            "--set", "simulation.truth_tau_z_s=0.8")
    assert f.exit_code == 0, f.output
    assert f.summary["incursions"] == 0 and f.summary["outcome"] == "completed"
    assert f.summary["min_clearance"]["buildings_ft"] > 0
    _check_limits(f, max_held_share=0.4)


def test_stopping_speed_covers_the_lag_and_the_braking():
    from ctgplan.planner.local_goal import stopping_speed_fps

    for d, a, lag in ((600.0, 6.0, 1.0), (100.0, 3.0, 0.5), (5.0, 6.0, 1.0)):
        v = stopping_speed_fps(d, a, lag)
        assert v * lag + v * v / (2 * a) == pytest.approx(d)
    assert stopping_speed_fps(600.0, 6.0, 0.0) == pytest.approx(np.sqrt(2 * 6.0 * 600.0))
    assert stopping_speed_fps(0.0, 6.0, 1.0) == 0.0


@pytest.mark.parametrize("mission", ["city_block.yaml", "u_trap.yaml", "city_block_over.yaml",
                                     "city_tour.yaml", "juan_de_fuca.yaml", "jacksboro.yaml"])
def test_legs_within_1_3_of_their_lower_bound(flown, mission):
    # the default local waypoint (in sight, the plan kept in the sight line's free region and
    # turned through street corners): measured 1.19 / 1.25 / 1.22 / 1.20 / 1.04-1.27 /
    # 1.04-1.28 (Jacksboro's contour hover leg W4 1.28); a leg the operator interrupted
    # (city_tour's stop_planner) is not the planner's time
    legs = [leg for leg in flown(mission).summary["legs"] if not leg["interrupted"]]
    assert legs and all(leg["time_ratio"] <= 1.3 for leg in legs), legs


@pytest.mark.xfail(strict=True, reason="helsinki's legs along the streets between 446 blocks "
                   "(1.71 / 2.21 / 1.79): the bound turns its corners at full speed and threads "
                   "5-20 ft gaps the map's lattice does not; the flight slows to 25-40 ft/s at "
                   "corners, as a turn in a 60 ft street needs. Its map keeps within 30 ft of the "
                   "waypoints to thread the streets; with the default 100 ft it flies over the "
                   "blocks at 1.16 / 1.50 / 1.19")
def test_helsinki_legs_within_1_3_of_their_lower_bound_not_yet(flown):
    assert all(leg["time_ratio"] <= 1.3 for leg in flown("helsinki.yaml").summary["legs"])


def test_sight_turn_through_turns_the_city_blocks_corner_inside_the_limits(tmp_path, flown):
    # local_goal.turn: through (the default) aims the plan round the corner (the union of
    # the two sight lines' free regions): faster than stopping at the turn (47 against 49 s,
    # measured), every limit held, the CTG clearance kept
    f = flown("city_block.yaml")
    stop = fly(tmp_path / "s", "city_block.yaml", "--set", "local_goal.turn=stop")
    assert stop.exit_code == 0 and stop.summary["outcome"] == "completed", stop.output
    s = f.summary
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["fallbacks"] == 0
    _check_limits(f)
    assert s["min_clearance"]["buildings_ft"] >= 20.0 - 0.5
    assert s["mission_time_s"] < stop.summary["mission_time_s"]
    assert s["legs"][0]["time_ratio"] <= 1.3


def test_city_block_in_wind_gusts_and_a_faster_truth_stays_within_limits(tmp_path):
    f = fly(tmp_path / "w", "city_block.yaml", "--seed", "2",
            "--set", "simulation.wind_speed_fps=20", "--set", "simulation.wind_from_deg=60",
            "--set", "simulation.gust_fps=5", "--set", "simulation.truth_tau_h_s=0.8",
            "--set", "simulation.truth_tau_z_s=0.8")
    assert f.exit_code == 0, f.output
    assert f.summary["incursions"] == 0
    # the truth's 0.8 s lag overshoots commands made for the model's 1 s: the envelope holds
    # the airframe at its limits there (a fifth of the samples), and nothing passes them
    _check_limits(f, max_held_share=0.4)
    assert f.summary["limits"]["envelope"]["accel_h"]["samples"] > 0
    # the plan carries the estimated push of the wind (milp.disturbance_gain): measured 56 s
    # and 27.5 ft from the buildings; the thesis's model (gain 0) flew 165 s, 18.1 ft from
    # them (with local_goal.turn: stop, 143 s and 7.6 ft)
    assert f.summary["mission_time_s"] < 80
    assert f.summary["min_clearance"]["buildings_ft"] > 15.0
    # the logged estimate: on average the steady push, drag 0.1/s x 20 ft/s toward 240 degrees
    push = np.array([s["disturbance_fps2"] for s in f.log.messages("/ctgplan/step")
                     if "disturbance_fps2" in s])
    assert len(push) > 30
    np.testing.assert_allclose(push[10:].mean(axis=0), 2.0 * np.array([np.cos(np.radians(240)),
                                                                       np.sin(np.radians(240))]),
                               atol=0.5)


def test_the_city_tour_lands_on_its_last_waypoint_in_the_wind_front(flown):
    # the last 100 s of the tour are flown in a 12 ft/s wind with 3 ft/s gusts: with the
    # wind's push estimated the vehicle hovers on E2 and lands 0.3 ft from it (measured);
    # the thesis's model hovered and landed 7 ft downwind
    f = flown("city_tour.yaml")
    x = track(f.log.topics).x
    e2 = next(w for w in load_mission(EXAMPLES / "city_tour.yaml").waypoints if w.name == "E2")
    assert f.summary["outcome"] == "completed" and x[-1, 2] < 1.0
    assert np.hypot(x[-1, 0] - e2.north_ft, x[-1, 1] - e2.east_ft) < 2.0


def test_a_terrain_leg_up_a_ridge_keeps_above_the_ground(tmp_path):
    # the local waypoint in sight on rising ground: its straight line clears the slope,
    # the plan (ground covered at speed, the climb behind) would not; with the way checked
    # as flown the leg completes (this flight aborted into the slope with 36 incursions
    # when the straight line was checked; the disc: 359 s, here 299 s)
    f = fly(tmp_path / "r", str(Path(__file__).parent / "missions" / "ridge_climb.yaml"))
    assert f.exit_code == 0, f.output
    assert f.summary["outcome"] == "completed" and f.summary["incursions"] == 0
    assert f.summary["fallbacks"] == 0
    assert f.summary["min_clearance"]["terrain_ft"] > 10.0
    _check_limits(f)


def test_a_transition_into_a_contour_leg_up_a_ridge_is_passed_at_the_legs_climb_speed(tmp_path):
    # R05 (terrain transition) is passed toward R06 (contour), which starts up the ridge:
    # the approach to R05 is bounded by the speed the contour leg's climb allows there, so
    # the contour leg never falls far under its band (135-175 ft). Without that bound:
    # 62.5 ft above the ground on R06 here (292 s), 12 ft on the 34 km route; with it
    # 138.5 ft (281 s)
    f = fly(tmp_path / "h", str(Path(__file__).parent / "missions" / "ridge_handover.yaml"))
    assert f.exit_code == 0, f.output
    assert f.summary["outcome"] == "completed" and f.summary["incursions"] == 0
    legs = {leg["waypoint"]: leg for leg in f.summary["legs"]}
    assert legs["R06"]["min_clearance_terrain_ft"] >= 135.0 - 10.0
    _check_limits(f)


def test_a_contour_leg_in_a_crosswind_stays_on_its_terrain_profile(tmp_path):
    # Jacksboro's W2 -> W3 in 15 ft/s wind from 30 degrees with gusts: the contour plane's
    # plan took the whole acceleration circle and the crosswind carried the vehicle across
    # the plane, off its terrain profile (thesis model, disturbance_gain 0: 104 ft into the
    # ground, 122 incursions, measured). With the push estimated, in the plane's model and
    # cancelled across it with the share of the circle it needs: 142 s (1.23), 133 ft
    # above the ground (the band is 150 - 15 ft), every limit held
    f = fly(tmp_path / "c", str(Path(__file__).parent / "missions" / "contour_wind.yaml"),
            "--seed", "2")
    assert f.exit_code == 0, f.output
    s = f.summary
    assert s["outcome"] == "completed" and s["incursions"] == 0 and s["fallbacks"] == 0
    assert s["min_clearance"]["terrain_ft"] > 125.0
    assert s["legs"][0]["time_ratio"] <= 1.3
    _check_limits(f)


def test_into_a_headwind_the_airspeed_stays_within_the_speed_limit(tmp_path):
    # a straight simple leg into a steady 20 ft/s headwind: the speed limit (131.2 ft/s) is
    # an airspeed limit. The ground speed at the limit flew 149.3 ft/s through the air
    # (1.138x, 20 s above it; measured before the cap); capped at 131.2 - |push| / drag the
    # ground speed stays near 111 ft/s and the airspeed at 0.987x (70 s instead of 67 s)
    f = fly(tmp_path / "h", str(Path(__file__).parent / "missions" / "headwind.yaml"))
    assert f.exit_code == 0, f.output
    s = f.summary
    assert s["outcome"] == "completed" and s["incursions"] == 0
    air = s["limits"]["flown"]["speed_air_h"]
    assert air["max_ratio"] <= 1.0 and air["time_above_s"] == 0.0
    ground = s["limits"]["flown"]["speed_h"]["max_ratio"] * 131.23
    assert 105.0 <= ground <= 131.23 - 20.0 + 1.0
    _check_limits(f)
    # the report's speeds figure draws the airspeed beside the ground speed
    from ctgplan.reports.analysis.run_data import run_view
    from ctgplan.reports.drawing.report_figures import speeds
    from ctgplan.reports.log.reader import read_log

    panel = speeds(run_view(read_log(f.out / "run.mcap"))).axes[0]
    drawn = {ln.get_label(): np.asarray(ln.get_ydata(), float) for ln in panel.lines}
    assert drawn["airspeed"].max() == pytest.approx(air["max_ratio"] * 131.23, rel=1e-3)
    assert drawn["horizontal speed"].max() < drawn["airspeed"].max()   # into the wind


def test_in_gusts_the_airspeed_keeps_a_margin_for_what_the_estimate_missed(tmp_path):
    # the same leg with 4 ft/s gusts (seed 0): the wind estimate follows a gust a step or
    # two late, so holding the airspeed at the limit of the estimated wind flew 1.050x the
    # limit through the air for 7.8 s (guidance.airspeed_gust_margin 0); twice the recent
    # peak of the wind the estimate missed kept off it (the default): 1.015x for 1.1 s
    f = fly(tmp_path / "g", str(Path(__file__).parent / "missions" / "headwind.yaml"),
            "--set", "simulation.gust_fps=4")
    assert f.exit_code == 0, f.output
    s = f.summary
    assert s["outcome"] == "completed" and s["incursions"] == 0
    air = s["limits"]["flown"]["speed_air_h"]
    assert air["max_ratio"] <= 1.02 and air["time_above_s"] <= 2.0
    _check_limits(f)
    # the margin is logged on every step with a push estimate, and the speed bound kept it:
    # at most the ground speed that holds the airspeed at the limit less the margin, in
    # the estimated wind (the leg flies due north, into it)
    steps = [m for m in f.log.messages("/ctgplan/step") if "wind_error_fps" in m]
    assert len(steps) > 50 and max(m["wind_error_fps"] for m in steps) > 2.0
    for m in steps:
        if m.get("speed_bound_fps") is not None and m["phase"] == "leg":
            w = np.array(m["disturbance_fps2"]) / 0.1
            air_left = 131.23 - m["wind_error_fps"]
            cap = w[0] + np.sqrt(max(air_left ** 2 - w[1] ** 2, 0.0))
            assert m["speed_bound_fps"] <= max(cap, 16.4) + 0.5 + 1e-6
