"""The closed loop's parts on hand-derived cases: local goal, truth and wind, monitor, events."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctgplan.missions.loader import load_mission
from ctgplan.missions.model import (
    AddBuilding,
    Building,
    DeleteWaypoint,
    Event,
    InsertWaypoint,
    MoveWaypoint,
    RemoveObstacle,
    Waypoint,
)
from ctgplan.missions.params import Params, apply_overrides
from ctgplan.planner.ctg_cache import CtgCache, window_box
from ctgplan.planner.events import apply_event
from ctgplan.planner.local_goal import (
    approach_speed_fps,
    contour_local_goal,
    ctg_local_goal,
    point_along,
    straight_local_goal,
)
from ctgplan.planner.monitor import clearances, incursions
from ctgplan.planner.phases import Phases
from ctgplan.planner.truth import SAT_BITS, TruthModel, Wind
from ctgplan.planner.vehicle import VehicleModel
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment
from ctgplan.terrain.world import World

from ..conftest import EXAMPLES


def test_point_along_cuts_the_path_where_it_leaves_the_disc():
    path = np.array([[0.0, 0, 10], [30, 0, 10], [30, 40, 10], [100, 40, 10]])
    # |(30, y) - 0| = 50 at y = 40: exactly the second corner
    p, final = point_along(path, path[0], 50.0)
    assert np.allclose(p, [30, 40, 10]) and not final
    # radius 34: on the second segment where 30^2 + y^2 = 34^2 -> y = 16
    p, _ = point_along(path, path[0], 34.0)
    assert np.allclose(p, [30, 16, 10])
    p, final = point_along(path, path[0], 1000.0)
    assert np.allclose(p, path[-1]) and final


@given(st.floats(1.0, 300.0), st.lists(st.tuples(st.floats(-200, 200), st.floats(-200, 200)),
                                       min_size=1, max_size=6))
def test_point_along_never_leaves_the_disc(radius, pts):
    path = np.array([[0.0, 0.0, 0.0]] + [[a, b, 0.0] for a, b in pts])
    p, final = point_along(path, path[0], radius)
    assert np.hypot(p[0], p[1]) <= radius + 1e-6
    if final:
        assert np.allclose(p, path[-1])


def test_straight_and_contour_local_goals():
    table = VehicleModel.from_params(Params().vehicle, Params().milp).speed_limit_fps
    lg = straight_local_goal(np.array([0.0, 0, 0]), np.array([300.0, 400, 0]), table)
    assert lg.distance_ft == pytest.approx(500) and lg.final
    # the §2.4.1 table: 300 ft -> 80 ft/s, 600 ft -> 131 ft/s, linear between
    assert lg.max_speed_fps == pytest.approx(80 + (131 - 80) * 200 / 300)
    ne, final = contour_local_goal(np.array([0.0, 0, 0]), np.array([0.0, 1000.0]), 600.0)
    assert np.allclose(ne, [0, 600]) and not final
    ne, final = contour_local_goal(np.array([0.0, 0, 0]), np.array([0.0, 500.0]), 600.0)
    assert np.allclose(ne, [0, 500]) and final
    # braking: sqrt(2 a d) + 1 ft/s below the table
    assert approach_speed_fps(50.0, 3.0, table) == pytest.approx(np.sqrt(300.0) + 1.0)
    assert approach_speed_fps(10.0, 3.0, table) == pytest.approx(np.sqrt(60.0) + 1.0)


def test_ctg_local_goal_stays_in_the_free_disc_and_the_map_route():
    world = World.from_mission(load_mission(EXAMPLES / "u_trap.yaml"))
    ctg = world.ctg_map("GOAL")
    table = VehicleModel.from_params(world.mission.params.vehicle, world.mission.params.milp).speed_limit_fps
    c = world.mission.params.ctg
    for pos in ([0.0, 0, 60], [850, 0, 60], [1000, -450, 60]):
        p = np.array(pos)
        lg = ctg_local_goal(ctg, world.env, p, 1965.0, table, c.clearance_ft, c.terrain_clearance_ft)
        assert lg is not None
        assert not world.env.segment_blocked(p[None], lg.goal_ft[None], c.clearance_ft)[0]
        assert lg.remaining_ft >= np.linalg.norm(lg.goal_ft - p) - 1e-6
        assert lg.max_speed_fps == pytest.approx(table(lg.distance_ft))
    # inside the U, 50 ft from the base: the disc is small and so is the speed bound
    p = np.array([1080.0, 0, 60])
    lg = ctg_local_goal(ctg, world.env, p, 1965.0, table, c.clearance_ft, c.terrain_clearance_ft)
    assert lg.disc_radius_ft < 200 and lg.max_speed_fps < 60


def test_truth_matches_the_planner_model_without_wind_and_wind_pushes():
    p = Params()
    truth, veh = TruthModel.from_params(p), VehicleModel.from_params(p.vehicle, p.milp)
    x0 = np.array([0.0, 0, 100, 20, -5, 1, 1, 0.5, -0.2])
    u = np.array([2.0, -1.0, 0.5])
    x = x0.copy()
    for _ in range(10):
        x, held = truth.step(x, u, np.zeros(2))
        assert held == 0                    # inside the envelope: the model, exactly
    assert np.allclose(x, veh.step(x0, u, veh.is_hover(x0)), atol=1e-9)   # exact ZOH, same lags
    # a steady 20 ft/s wind from the north (drag 0.1/s) pushes south at 2 ft/s^2:
    # after 1 s the velocity is 2 ft/s lower and the position 1 ft further south
    pw, _ = apply_overrides(p, {"simulation": {"wind_speed_fps": 20.0, "wind_from_deg": 0.0}})
    wind = Wind(pw, seed=0)
    x = np.zeros(9)
    for _ in range(10):
        x, _ = truth.step(x, np.zeros(3), wind.advance())
    assert x[3] == pytest.approx(-2.0) and x[0] == pytest.approx(-1.0) and x[4] == pytest.approx(0.0)


def test_truth_envelope_holds_the_airframe_limits_and_says_when():
    p = Params()
    v = p.vehicle
    truth = TruthModel.from_params(p)
    x = np.array([0.0, 0, 100, 60, 0, 0, 0, 0, 0])
    flags, xs = [], []
    for _ in range(30):         # commands twice the limits, every axis
        x, held = truth.step(x, np.array([-30.0, 30.0, 30.0]), np.zeros(2))
        flags.append(held)
        xs.append(x.copy())
    xs = np.array(xs)
    assert np.hypot(xs[:, 6], xs[:, 7]).max() <= v.max_accel_h_cruise_fps2 + 1e-9
    assert xs[:, 8].max() <= v.max_accel_z_fps2 + 1e-9
    assert xs[:, 5].max() <= v.max_speed_z_fps + 1e-9
    # at the vertical speed limit the climb stops accelerating
    assert xs[-1, 5] == pytest.approx(v.max_speed_z_fps) and xs[-1, 8] <= 0.0
    assert all(f & SAT_BITS["accel_h"] for f in flags[5:]) and flags[-1] & SAT_BITS["speed_z"]
    # the envelope off: the lagged model follows the command past the limits (a drill)
    off, _ = apply_overrides(p, {"simulation": {"envelope": False}})
    x = np.zeros(9)
    for _ in range(30):
        x, held = TruthModel.from_params(off).step(x, np.array([30.0, 0, 0]), np.zeros(2))
        assert held == 0
    assert x[6] > 2 * v.max_accel_h_cruise_fps2


def test_gusts_are_seeded_and_have_their_spread():
    p, _ = apply_overrides(Params(), {"simulation": {"gust_fps": 5.0, "gust_tau_s": 2.0}})
    a, b, c = Wind(p, 1), Wind(p, 1), Wind(p, 2)
    va = np.array([a.advance() for _ in range(20000)])
    vb = np.array([b.advance() for _ in range(20000)])
    vc = np.array([c.advance() for _ in range(200)])
    assert np.array_equal(va, vb) and not np.allclose(va[:200], vc)
    # push = drag * gust: std 0.1 * 5 = 0.5 ft/s^2 (Gauss-Markov, stationary)
    assert va.std(axis=0) == pytest.approx([0.5, 0.5], rel=0.15)


def test_monitor_clearances_and_incursions():
    env = Environment(FlatTerrain(100.0),
                      (Building("B", 0.0, 0.0, 100.0, 50.0, 40.0),),
                      ())
    pts = np.array([[0.0, 60.0, 120.0],      # 35 ft beside the 50 ft-wide building
                    [0.0, 0.0, 170.0],       # 30 ft above its top (140 ft MSL)
                    [0.0, 0.0, 130.0],       # inside
                    [500.0, 0.0, 99.0]])     # 1 ft below the ground
    c = clearances(env, pts)
    assert c.building_ft[:3] == pytest.approx([35.0, 30.0, 0.0])
    assert c.terrain_ft == pytest.approx([20.0, 70.0, 30.0, -1.0])
    inc = incursions(c, np.arange(4.0), pts, ground_contact_ft=0.5)
    assert [(i.at_s, i.kind, i.obstacle) for i in inc] == [(2.0, "building", "B"), (3.0, "terrain", "ground")]


def test_events_edit_the_world_and_keep_the_phases_in_place():
    world = World.from_mission(load_mission(EXAMPLES / "jacksboro.yaml"))
    seq = Phases(world)
    seq.p.phase, seq.p.index = "leg", 2                     # flying to W3
    x = np.zeros(9)
    wp = Waypoint("NEW", world.mission.waypoints[0].type, 0.0, 0.0, 100.0,
                  world.mission.waypoints[0].alt_ref)
    for action, expected in ((InsertWaypoint(wp, before="W1"), "W3"),
                             (DeleteWaypoint("W1"), "W3"),
                             (DeleteWaypoint("W3"), "W4"),
                             (MoveWaypoint("W4", 10.0, 20.0), "W4")):
        world, change = apply_event(world, Event(1.0, action))
        seq.on_change(world, change, x)
        assert seq.current(world).name == expected
    assert (world.mission.waypoint("W4").north_ft, world.mission.waypoint("W4").east_ft) == (10, 20)
    b = Building("POP", 0.0, 0.0, 10.0, 10.0, 10.0)
    world, change = apply_event(world, Event(2.0, AddBuilding(b)))
    assert change.kind == "obstacles" and "POP" in world.env.names
    world, change = apply_event(world, Event(3.0, RemoveObstacle("POP")))
    assert "POP" not in world.env.names and len(change.footprints) == 1


def test_maps_checked_before_flight_are_flown_and_a_bare_flight_maps_during_the_climb():
    from ctgplan.planner.closed_loop import Flight
    from ctgplan.planner.records import MapRecord, TransitionRecord
    from ctgplan.planner.validate import validate

    world = World.from_mission(load_mission(EXAMPLES / "city_tour.yaml"))
    first = world.mission.waypoints[0].name

    def until_take_off_ends(flight):
        seen = []
        for r in flight.records():
            if isinstance(r, MapRecord):
                seen.append(r.note)
            if isinstance(r, TransitionRecord) and "take-off" in r.transition.detail:
                return seen
        raise AssertionError("no take-off")

    bare = until_take_off_ends(Flight(world))           # thesis §4.3: mapped while climbing
    assert [(n.waypoint, n.reason) for n in bare] == [(first, "fast take-off: first leg")]
    cache = CtgCache()
    assert [f for f in validate(world, cache=cache) if f.severity == "error"] == []
    ref = cache.get(world, first, None, "unused")       # already there: no new map
    seeded = until_take_off_ends(Flight(world, cache=cache))
    # every map the checks built is logged at the first step; none is built again
    assert {n.reason for n in seeded} == {"checked before flight"}
    assert sorted(n.waypoint for n in seeded) == sorted(
        w.name for w in world.mission.waypoints if w.type.uses_ctg)
    assert cache.get(world, first, None, "unused") is ref


def test_a_finished_legs_map_leaves_the_cache_and_the_next_ones_stay():
    from ctgplan.planner.closed_loop import Flight
    from ctgplan.planner.records import StepRecord, TransitionRecord
    from ctgplan.planner.validate import validate

    world = World.from_mission(load_mission(EXAMPLES / "city_tour.yaml"))
    names = [w.name for w in world.mission.waypoints if w.type.uses_ctg]
    cache = CtgCache()
    validate(world, cache=cache)
    assert all(cache.has(world, n) for n in names)
    records = Flight(world, cache=cache).records()
    for r in records:
        if isinstance(r, TransitionRecord) and r.transition.kind == "arrival":
            break
    for r in records:                      # on to the next planning step's record
        if isinstance(r, StepRecord):
            break
    # one step after the first arrival: that leg's map is gone, the legs ahead keep theirs
    assert not cache.has(world, names[0])
    assert all(cache.has(world, n) for n in names[1:] if n != names[0])
    phases = Phases(world)
    assert phases.behind(world) == set()


@given(gain=st.floats(0.1, 1.0), wind=st.floats(1.0, 30.0), frm=st.floats(0.0, 360.0))
def test_the_disturbance_estimate_takes_up_a_steady_winds_push_geometrically(gain, wind, frm):
    # steady wind: the truth's push is drag * wind (Wind.advance), constant, which the model with
    # the push as its drift predicts exactly; each step the estimate closes ``gain`` of the
    # gap, so after k steps (1 - gain)^k of the push is left
    from ctgplan.planner.step import predict, update_disturbance

    p, _ = apply_overrides(Params(), {"simulation": {"wind_speed_fps": wind, "wind_from_deg": frm},
                                      "milp": {"disturbance_gain": gain}})
    truth, veh = TruthModel.from_params(p), VehicleModel.from_params(p.vehicle, p.milp)
    w = Wind(p, seed=0)
    push = w.advance()
    x, d, u = np.zeros(9), np.zeros(2), np.array([0.5, -0.3, 0.0])
    for k in range(1, 6):
        xp = predict(veh.with_disturbance(d), x, u)
        for _ in range(10):
            x, _ = truth.step(x, u, w.advance())
        d = update_disturbance(d, xp, x, 1.0, gain, 100.0)
        assert np.linalg.norm(push - d) == pytest.approx((1 - gain) ** k * np.linalg.norm(push),
                                                          abs=1e-9)
    # the model with the exact push predicts the truth exactly
    xp = predict(veh.with_disturbance(push), x, u)
    for _ in range(10):
        x, _ = truth.step(x, u, w.advance())
    np.testing.assert_allclose(xp, x, atol=1e-9)
    # the estimate is held at its limit
    held = update_disturbance(np.zeros(2), np.zeros(9), np.r_[0, 0, 0, 30.0, 40.0, 0, 0, 0, 0],
                              1.0, 1.0, 5.0)
    np.testing.assert_allclose(held, [3.0, 4.0])


def test_the_damping_across_the_contour_plane_cancels_a_crosswinds_push():
    # a plane due north; a push of 1.5 ft/s^2 east (across it). At rest, the plane's plan
    # holding still: the commands across the plane cancel the push (the truth with the
    # push stays on the plane), the plane keeps the rest of the acceleration circle
    from ctgplan.planner.task_solver import _from_plane, _plane_share
    from ctgplan.planner.tasks import ContourTask

    p = Params()
    veh2 = VehicleModel.from_params(p.vehicle, p.milp, axes=2)
    task = ContourTask(origin_ne_ft=np.zeros(2), direction_ne=np.array([1.0, 0.0]), goal_w_ft=600.0,
                       w_ft=np.array([0.0, 600.0]), ground_ft=np.array([0.0, 0.0]), height_ft=200.0,
                       margin_plus_ft=25.0, margin_minus_ft=15.0, max_segments=5, max_speed_fps=131.0,
                       margin_w_ft=10.0, margin_z_ft=5.0, stay=False, cross_gain_per_s=0.5)
    c = np.array([0.0, 1.0])                       # across: east
    push = np.array([0.0, 1.5])
    h = 10
    plane_states, plane_inputs = np.zeros((h + 1, 6)), np.zeros((h, 2))
    states, inputs = _from_plane(plane_states, plane_inputs, np.zeros(9), task,
                                 veh2.with_disturbance(np.array([push @ c])))
    truth = VehicleModel.from_params(p.vehicle, p.milp).with_disturbance(push)
    flown = truth.simulate(np.zeros(9), inputs, np.ones(h, bool))
    np.testing.assert_allclose(flown[:, :6], states[:, :6], atol=1e-9)   # the prediction is the truth's
    # it drifts 3.6 ft while the 1 s lag builds the counter-acceleration, then holds (the
    # damping alone, -gain * v, would settle at push / gain = 3 ft/s across: 30 ft in 10 s)
    assert np.abs(flown[:, 1]).max() < 4.0 and abs(flown[-1, 1] - flown[5, 1]) < 1.0
    assert abs(flown[-1, 4]) < 0.2
    assert inputs[-1, 1] == pytest.approx(-1.5, abs=0.05)
    a = veh2.hover.max_accel_h_fps2
    kept = _plane_share(veh2, 1.5)
    assert kept.hover.max_accel_h_fps2 == pytest.approx(np.sqrt(a * a - 1.5 ** 2))
    assert _plane_share(veh2, 0.1 * a - 1e-6).hover.max_accel_h_fps2 == a
    # a need past the circle: the plane keeps the braking its speed bound counts on, and
    # never under a tenth of the limit
    assert _plane_share(veh2, 40.0, 3.0).hover.max_accel_h_fps2 == pytest.approx(3.0)
    assert _plane_share(veh2, 40.0, 0.0).hover.max_accel_h_fps2 == pytest.approx(0.1 * a)
    assert _plane_share(veh2, 40.0, 2 * a).hover.max_accel_h_fps2 == pytest.approx(a)


class _Ramp:
    """Ground rising east at 0.2 ft per ft."""

    def height_ft(self, north_ft, east_ft, strict=True):
        return 0.2 * np.asarray(east_ft, float) + 0.0 * np.asarray(north_ft, float)


def test_the_drift_across_a_contour_plane_is_checked_against_the_ground_it_flies_to():
    # a plane due north over ground rising east (0.2 ft/ft); the horizon is 15 s
    from dataclasses import replace

    from ctgplan.planner.task_builder import drift_rise_ft

    world = replace(World.from_mission(load_mission(EXAMPLES / "jacksboro.yaml")), terrain=_Ramp())
    p = world.mission.params
    veh = VehicleModel.from_params(p.vehicle, p.milp)
    h_s = p.milp.horizon_steps * veh.dt_s
    d, w = np.array([1.0, 0.0]), np.linspace(0.0, 600.0, 13)
    ground = np.zeros_like(w)                      # the profile along the plane: east 0

    def state(v_north, v_east):
        x = np.zeros(9)
        x[3:5] = v_north, v_east
        return x

    # 80 ft/s east, across the plane: 1,200 ft east in 15 s, 240 ft higher
    assert drift_rise_ft(world, state(0.0, 80.0), d, w, ground, veh) == pytest.approx(0.2 * 80 * h_s)
    # along the plane, or across it toward lower ground: nothing rises
    assert drift_rise_ft(world, state(80.0, 0.0), d, w, ground, veh) == pytest.approx(0.0)
    assert drift_rise_ft(world, state(40.0, -80.0), d, w, ground, veh) == pytest.approx(0.0)
    # at rest in a 1 ft/s^2 push east: 112.5 ft east in 15 s
    pushed = veh.with_disturbance(np.array([0.0, 1.0]))
    assert drift_rise_ft(world, state(0.0, 0.0), d, w, ground, pushed) == \
        pytest.approx(0.2 * 0.5 * h_s ** 2)


def test_a_parameter_event_that_sets_the_gain_to_0_flies_the_thesis_model():
    from ctgplan.planner.step import PlanningStep

    step = PlanningStep(Params(), CtgCache())
    step.push_fps2 = np.array([1.5, 0.0])
    assert step._vehicle().push_fps2 == pytest.approx(1.5)
    off, _ = apply_overrides(Params(), {"milp": {"disturbance_gain": 0.0}})
    step.reconfigure(off)
    assert step._vehicle().drift is None


def test_the_wind_the_estimate_missed_is_kept_as_a_decaying_peak_and_comes_off_the_airspeed():
    # a one-step velocity error of (0.3, 0.4) ft/s over 1 s, as a push 0.5 ft/s^2, over the
    # drag 0.1 /s: the estimate missed 5 ft/s of wind. Kept as a peak decaying by a fifth
    # a step, it comes off the airspeed the speed bound holds (guidance.airspeed_gust_margin,
    # 2, times it; 0: none); a step predicted exactly adds nothing
    from ctgplan.planner.step import PlanningStep, wind_miss_fps

    miss = np.zeros(9)
    miss[3:5] = 0.3, 0.4
    assert wind_miss_fps(np.zeros(9), miss, 1.0, 0.1) == pytest.approx(5.0)
    assert wind_miss_fps(np.zeros(9), miss, 1.0, 0.0) == 0.0        # no drag: no wind
    step = PlanningStep(Params(), CtgCache())
    step.observe(np.zeros(9), miss)
    assert step.wind_error_fps == pytest.approx(5.0)
    for k in range(1, 4):
        step.observe(np.zeros(9), np.zeros(9))
        assert step.wind_error_fps == pytest.approx(5.0 * 0.8 ** k)
    veh = step._vehicle()
    k = Params().guidance.airspeed_gust_margin
    assert k == 2.0 and veh.wind_error_fps == pytest.approx(k * 5.0 * 0.8 ** 3)
    vmax = Params().vehicle.max_speed_h_fps
    wind = step.push_fps2 / 0.1
    heading = -wind / np.linalg.norm(wind)                           # into the wind
    assert veh.ground_speed_cap_fps(0.1, heading) == pytest.approx(
        vmax - k * 5.0 * 0.8 ** 3 - np.linalg.norm(wind))
    off, _ = apply_overrides(Params(), {"guidance": {"airspeed_gust_margin": 0.0}})
    step.reconfigure(off)
    assert step._vehicle().ground_speed_cap_fps(0.1, heading) == pytest.approx(
        vmax - np.linalg.norm(wind))


def test_a_fast_motion_across_the_contour_plane_is_damped_first_when_its_ground_rises():
    # a plane due north over flat ground, the vehicle 150 ft up moving 40 ft/s along it and
    # 80 ft/s across it (a transition passed at speed into a turn)
    from ctgplan.planner.step import Models
    from ctgplan.planner.task_solver import solve_task
    from ctgplan.planner.tasks import ContourTask

    m = Models(Params())
    w = np.linspace(0.0, 600.0, 13)
    x0 = np.zeros(9)
    x0[2:5] = 150.0, 40.0, 80.0
    a = m.vehicle.hover.max_accel_h_fps2

    def across_after(damp_first):
        task = ContourTask(origin_ne_ft=np.zeros(2), direction_ne=np.array([1.0, 0.0]), goal_w_ft=600.0,
                           w_ft=w, ground_ft=np.zeros_like(w), height_ft=150.0, margin_plus_ft=25.0,
                           margin_minus_ft=15.0, max_segments=5, max_speed_fps=131.0, margin_w_ft=10.0,
                           margin_z_ft=5.0, stay=False, cross_gain_per_s=0.5, center_weight=0.0,
                           plane_keep_fps2=3.0, damp_first=damp_first)
        plan = solve_task(task, m.vehicle, m.vehicle2, x0, m.settings, m.options)
        assert plan.ok
        return plan.states[:, 4], np.hypot(plan.states[:, 6], plan.states[:, 7])

    v_left, acc_left = across_after(False)
    v_first, acc_first = across_after(True)
    # left what the plane's plan leaves (it speeds up along the plane at the limit), the
    # motion across hardly slows; damped first it gets all but the 3 ft/s^2 the plane
    # keeps, and the plan stays inside the acceleration circle either way
    # (measured: 80.0 -> 80.0 and 73.7 after 15 s; damped first 53.3 after 5 s, -1.5 at 15 s)
    assert v_left[5] == pytest.approx(80.0, abs=1.0) and v_left[-1] > 70.0
    assert v_first[5] < 60.0 and abs(v_first[-1]) < 5.0
    assert acc_left.max() <= a * 1.001 and acc_first.max() <= a * 1.001


def test_the_turn_that_took_jacksboro_into_the_ground_is_seen_by_the_drift_check():
    # the predicted state and push of the step after W3 in 20 ft/s wind from 300 degrees
    # with 4 ft/s gusts (seed 2), logged by the code before the check: W3 passed at
    # 104 ft/s, 71.5 ft/s across W4's contour plane; that flight went 115 ft into the
    # ground 17-27 s later. The ground under the drift rises 182 ft above the plane's
    # profile within the horizon (the band's lower margin is 15 ft); flying along the
    # plane at the same speed, nothing rises
    from ctgplan.planner.task_builder import drift_rise_ft

    world = World.from_mission(load_mission(EXAMPLES / "jacksboro.yaml"))
    p = world.mission.params
    calm = VehicleModel.from_params(p.vehicle, p.milp)
    veh = calm.with_disturbance(np.array([-1.089, 2.082]))
    xp = np.array([5405.32, 16179.17, 1150.66, -92.31, 46.68, 0.0, 5.34, -3.82, 0.01])
    goal = np.array([4831.25, 16004.71])            # the contour local goal, 600 ft ahead
    d = (goal - xp[:2]) / np.linalg.norm(goal - xp[:2])
    w = np.linspace(0.0, 600.0, 13)
    ground = world.terrain.height_ft(*(xp[:2] + np.outer(w, d)).T)
    assert drift_rise_ft(world, xp, d, w, ground, veh) > 150.0
    along = xp.copy()
    along[3:5] = (xp[3:5] @ d) * d
    assert drift_rise_ft(world, along, d, w, ground, calm) < 1.0


def test_a_map_whose_edge_is_ahead_is_replaced_by_a_wider_one_a_fixed_step_later():
    """The window's edge within the lead time (on the plan's way, or straight on without one):
    a larger map (margin: the profile's plus the
    turn radius) is computed ahead, flagged off the critical path, and taken from its step
    on, not before; a vehicle that leaves the window meanwhile takes it at once."""
    world = World.from_mission(load_mission(EXAMPLES / "u_trap.yaml"))
    cache = CtgCache()
    old = cache.get(world, "GOAL", None, "leg")
    n0, e0, n1, e1 = window_box(old).bounds
    centre = np.array([(n0 + n1) / 2, (e0 + e1) / 2, 60.0])
    near_east = np.array([(n0 + n1) / 2, e1 - 50.0, 60.0])
    assert not cache.nearing_edge(world, "GOAL", centre, np.array([10.0, 0, 0]), 3.0)
    assert not cache.nearing_edge(world, "GOAL", near_east, np.array([0, -40.0, 0]), 3.0)
    assert not cache.nearing_edge(world, "GOAL", near_east, np.array([0, 40.0, 0]), 0.0)
    assert cache.nearing_edge(world, "GOAL", near_east, np.array([0, 40.0, 0]), 3.0)
    # the plan's way decides where there is one: a plan that turns back before the edge keeps
    # the map, one that runs on past it does not
    back = near_east[:2] + np.array([[0.0, -10.0], [0.0, -40.0], [-30.0, -80.0]])
    on = near_east[:2] + np.array([[0.0, 40.0], [0.0, 80.0], [0.0, 120.0]])
    assert not cache.nearing_edge(world, "GOAL", near_east, np.array([0, 40.0, 0]), 3.0, back)
    assert cache.nearing_edge(world, "GOAL", near_east, np.array([0, -40.0, 0]), 3.0, on)
    turn_ft = 250.0
    cache.take_notes()
    cache.ahead(world, "GOAL", near_east, turn_ft, ready_step=7)
    [note] = cache.take_notes()
    base = world.mission.params.ctg.urban.margin_ft
    assert note.background and note.reason == "window edge ahead"
    assert note.margin_ft == max(2 * base, base + turn_ft)
    # one computed ahead at a time; the current map until its step, then the new one
    assert not cache.nearing_edge(world, "GOAL", near_east, np.array([0, 40.0, 0]), 3.0)
    assert cache.current(world, "GOAL", near_east, 6) is old
    new = cache.current(world, "GOAL", near_east, 7)
    new_east = window_box(new).bounds[3]
    assert new_east >= near_east[1] + note.margin_ft - new.decomposition.window.fine_ft * 2
    assert new_east > e1
    assert cache.take_notes() == []                      # nothing computed again
    # left before its step: the map computed ahead is taken at once, not computed again
    cache2 = CtgCache()
    cache2.get(world, "GOAL", None, "leg")
    cache2.ahead(world, "GOAL", near_east, turn_ft, ready_step=50)
    cache2.take_notes()
    outside = near_east + np.array([0, 80.0, 0])
    taken = cache2.remap(world, "GOAL", outside, turn_ft)
    assert cache2.take_notes() == [] and cache2.current(world, "GOAL", outside, 1) is taken
