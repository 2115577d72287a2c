"""What each waypoint type, take-off and landing mode does, read from the flown logs."""

from __future__ import annotations

import numpy as np
import pytest

from ctgplan.missions.loader import load_mission
from ctgplan.missions.model import WaypointType

from .conftest import EXAMPLES


def _state_at(f, t_s):
    t, x = f.times(), f.states()
    return x[np.searchsorted(t, t_s - 1e-9)]


@pytest.mark.parametrize("mission", ["jacksboro.yaml", "city_tour.yaml"])
def test_hover_waypoints_end_at_rest_and_transitions_pass_at_speed(flown, mission):
    f = flown(mission)
    m = load_mission(EXAMPLES / mission)
    g = m.params.guidance
    types = {w.name: w.type for w in m.waypoints}
    arrivals = f.transitions("arrival")
    assert [a["transition"]["name"] for a in arrivals] == [w.name for w in m.waypoints]
    for a in arrivals:
        x = _state_at(f, a["t_s"])
        speed = float(np.hypot(x[3], x[4]))
        if types[a["transition"]["name"]].hover:
            assert speed <= g.rest_speed_fps and abs(x[5]) <= g.rest_speed_fps, a
        else:
            assert speed > 20.0, a          # passed without stopping


@pytest.mark.parametrize("mission", ["jacksboro.yaml", "juan_de_fuca.yaml"])
def test_contour_legs_ride_the_commanded_height_inside_their_band(flown, mission):
    f = flown(mission)
    m = load_mission(EXAMPLES / mission)
    steps = f.log.messages("/ctgplan/step")
    states = f.log.messages("/ctgplan/state")
    contour = {w.name: w for w in m.waypoints if w.type in (WaypointType.CONTOUR_HOVER,
                                                           WaypointType.CONTOUR_TRANSITION)}
    assert len(contour) == 2
    for name, w in contour.items():
        leg = [(s, st) for s, st in zip(steps, states) if s.get("waypoint") == name]
        assert all(s["task"] in ("contour", "go") for s, _ in leg)
        assert sum(s["task"] == "contour" for s, _ in leg) > 20
        agl = np.concatenate([[float(v) for v in st["terrain_ft"]] for s, st in leg
                              if s["task"] == "contour"])
        lo, hi = w.alt_ft - m.params.contour.margin_minus_ft, w.alt_ft + m.params.contour.margin_plus_ft
        inside = (agl >= lo) & (agl <= hi)
        # from the first sample in the band on (before it: the climb or descent from the
        # previous leg's height), >= 99.5 % inside, never more than 5 ft out (the band is
        # soft; measured 100 % on all four legs), and near the commanded height (measured
        # medians 150.0, 200.0, 150.0 and, on Jacksboro's W3, mostly a descent flown at the
        # speed the band's upper margin allows, 155.5; the thesis's eq. 3.47 alone rides the
        # lower edge on climbs: 136-143 ft for 150 when flown slowly)
        agl = agl[np.argmax(inside):]
        assert ((agl >= lo) & (agl <= hi)).mean() >= 0.995, name
        assert agl.min() >= lo - 5.0 and agl.max() <= hi + 5.0, name
        assert abs(np.median(agl) - w.alt_ft) <= 7.0, (name, np.median(agl))
        assert np.median(agl) >= w.alt_ft - 3.0, (name, np.median(agl))    # never low
        # and every contour step fitted the terrain and flew the contour MILP
        forms = {q["formulation"] for s, _ in leg for q in s["solves"] if s["task"] == "contour"}
        assert forms == {"terrain_fit", "contour"}
        # each contour step logs whether the motion across its plane went first (calm
        # Jacksboro: 2 steps, after the turn at W3)
        damp = [s.get("damp_first") for s, _ in leg if s["task"] == "contour"]
        assert all(isinstance(v, bool) for v in damp) and sum(damp) <= 5, name


def _phase_rows(f, prefix):
    ph = f.phases()
    return np.char.startswith(ph.astype(str), prefix)


def _assert_rate(f, sel, lo, hi, settle_s=0.0):
    """The MILP bounds the vertical speed at its planning steps (whole seconds); between
    them the lagged acceleration overshoots a little (40 %, at least 0.5 ft/s). ``settle_s``:
    the time a new stage needs to slow from the previous stage's rate."""
    x, t = f.states(), f.times()
    sel = sel & (t >= t[sel][0] + settle_s)
    whole = np.isclose(t, np.round(t))
    vz = x[sel & whole, 5]
    assert vz.min() >= lo - 0.05 and vz.max() <= hi + 0.05
    slack = max(0.4 * max(abs(lo), abs(hi)), 0.5)
    assert x[sel, 5].min() >= lo - slack and x[sel, 5].max() <= hi + slack


def test_normal_take_off_climbs_at_2_fps_to_100_ft_and_hovers(flown):
    f = flown("jacksboro.yaml")
    tp = load_mission(EXAMPLES / "jacksboro.yaml").params.takeoff
    x, sel = f.states(), _phase_rows(f, "takeoff")
    _assert_rate(f, sel, -0.1, tp.normal_climb_fps)
    end = f.transitions("phase")[0]
    assert end["transition"]["detail"] == "take-off complete"
    last = _state_at(f, end["t_s"])
    ground0 = x[0, 2]
    assert abs(last[2] - ground0 - tp.normal_height_ft) <= 5.0 and abs(last[5]) < 1.5
    assert end["t_s"] >= tp.normal_height_ft / tp.normal_climb_fps


def test_fast_take_off_goes_straight_on_at_50_ft(flown):
    f = flown("city_tour.yaml")
    tp = load_mission(EXAMPLES / "city_tour.yaml").params.takeoff
    _assert_rate(f, _phase_rows(f, "takeoff"), -0.1, tp.fast_climb_fps)
    end = f.transitions("phase")[0]
    assert end["transition"]["detail"] == "take-off (fast) complete"
    assert _state_at(f, end["t_s"])[2] >= tp.fast_height_ft - 1.0
    # the first leg's map is ready before the climb ends: `fly` keeps the map its checks
    # before flight built (a Flight without them computes it during the climb)
    maps = f.log.messages("/ctgplan/map")
    first = load_mission(EXAMPLES / "city_tour.yaml").waypoints[0].name
    assert maps[0]["note"]["waypoint"] == first and maps[0]["t_s"] < end["t_s"]
    assert maps[0]["note"]["reason"] == "checked before flight"
    assert [m["note"]["waypoint"] for m in maps].count(first) == 1


@pytest.mark.parametrize("mission,fast", [("jacksboro.yaml", False), ("city_tour.yaml", True)])
def test_landing_stages_rates_and_touchdown(flown, mission, fast):
    f = flown(mission)
    m = load_mission(EXAMPLES / mission)
    lp = m.params.landing
    stages = [p["transition"]["name"] for p in f.transitions("phase") if
              p["transition"]["name"].startswith("landing")]
    assert stages[:4] == ["landing:approach", "landing:descend", "landing:low", "landing:final"]
    x, ph = f.states(), f.phases().astype(str)
    descent = lp.fast_descent_fps if fast else lp.descent_fps
    for stage, rate in (("landing:descend", descent), ("landing:low", descent),
                        ("landing:final", lp.final_descent_fps)):
        _assert_rate(f, ph == stage, -rate, 0.5, settle_s=3.0)
    touch = f.transitions("touchdown")
    assert len(touch) == 1
    last = x[-1]
    wp = m.waypoints[-1]
    assert np.hypot(last[0] - wp.north_ft, last[1] - wp.east_ft) <= lp.recentre_radius_ft
    assert f.summary["min_clearance"]["terrain_all_phases_ft"] >= -0.5


def test_stop_planner_hovers_in_place_until_launched_and_parameters_change_in_flight(flown):
    f = flown("city_tour.yaml")
    x, t = f.states(), f.times()
    events = {e["description"]: e["t_s"] for e in f.log.messages("/ctgplan/event")}
    stop, launch = events["stop planner"], events["launch planner"]
    # stopped mid-leg at speed: it brakes at the acceleration limit (after the 1 s lag)
    # and holds; from the braking time on it hovers, within the braking distance (and
    # the wind's drift) of where it was stopped
    at_stop = x[np.searchsorted(t, stop)]
    v = float(np.hypot(at_stop[3], at_stop[4]))
    a = load_mission(EXAMPLES / "city_tour.yaml").params.vehicle.max_accel_h_hover_fps2
    assert v > 40.0
    held = (t >= stop + 1.0 + v / a + 5.0) & (t < launch)
    assert held.sum() > 20 and np.hypot(x[held, 3], x[held, 4]).max() < 3.0
    assert np.hypot(*(x[held, :2] - at_stop[:2]).T).max() < v + v * v / (2 * a) + 30.0
    after = (t > launch + 5) & (t < launch + 15)
    assert np.hypot(x[after, 3], x[after, 4]).max() > 10.0
    phases = set(f.phases()[(t > stop) & (t < launch)])
    assert phases == {"hold"}
    # the leg held by the operator says so and is not the worst leg's time ratio
    legs = {leg["waypoint"]: leg for leg in f.summary["legs"]}
    assert legs["E2"]["interrupted"] and legs["E2"]["held_s"] == pytest.approx(launch - stop, abs=1.0)
    assert not legs["E1"]["interrupted"] and legs["E1"]["held_s"] == 0.0
    assert f.summary["max_time_ratio"] == legs["E1"]["time_ratio"] < legs["E2"]["time_ratio"]
    # the wind front of set_parameters at 30 s: calm before, 12 ft/s from the east after
    wind = np.concatenate([np.column_stack([m["wind_north_fps"], m["wind_east_fps"]])
                           for m in f.log.messages("/ctgplan/state")])
    assert np.allclose(wind[t < events["set parameters simulation"]], 0.0)
    late = t > events["set parameters simulation"] + 1
    assert wind[late, 1].mean() == pytest.approx(-12.0, abs=2.0)


def test_over_the_sea_the_vehicle_stays_above_its_surface_plus_the_clearance(flown):
    # juan_de_fuca: the DEM holds the sea floor (down to -161 ft under W1); the ground the
    # planner, the monitor and the AGL altitudes use is the surface at 0 ft MSL
    from ctgplan.terrain.world import World

    f = flown("juan_de_fuca.yaml")
    m = load_mission(EXAMPLES / "juan_de_fuca.yaml")
    world = World.from_mission(m)
    assert f.summary["outcome"] == "completed" and f.summary["incursions"] == 0
    x, phases = f.states(), f.phases()
    sea = world.terrain.below_sea_level(x[:, 0], x[:, 1])
    flying = phases == "leg"
    assert sea.mean() > 0.4                                  # most of the flight is over water
    clearance = m.params.ctg.terrain_clearance_ft
    over = sea & flying
    assert over.sum() > 1000
    assert x[over, 2].min() >= clearance, x[over, 2].min()
    # the waypoints "200 / 150 ft AGL" over the water are 200 / 150 ft MSL, not 40 / -10
    assert [round(float(world.position_ft(w)[2])) for w in m.waypoints[:2]] == [200, 150]
    # the band of the contour leg to W1 is kept above the surface, not above the sea floor
    assert x[over, 2].min() >= m.waypoints[0].alt_ft - m.params.contour.margin_minus_ft - 60
