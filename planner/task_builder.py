"""The step's task from the predicted state (thesis §4.3.2): pure functions.

Given the phase (:class:`.phases.PhaseState`), the predicted state and, for a
CTG leg, the leg's map, :func:`build_task` returns what the step must achieve;
it reads the world and changes nothing. The maps it needs are named first by
:func:`map_requests` (computed ahead: the fast take-off's first leg, the next
leg's near the end of a transition) and :func:`leg_map` (the current leg's),
so that the planning step (:mod:`.step`) computes them where it can be seen.

- simple types 0, 3: straight to the waypoint; type 3 passes it on the way to
  the next one (multi-waypoint MILP, §3.1);
- urban and terrain types 1, 2, 6, 7: the local waypoint on the CTG map
  (§2.4.1, or the ``sight`` rule); :data:`OFF_WINDOW` when the vehicle has
  left the map's window (the step maps again from where it is);
- contour types 4, 5: the terrain along the line to the local goal, for the
  terrain fit and the contour MILP (§3.2);
- take-off, landing stages and hold: hover goals with vertical rate ranges.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import shapely
from numpy.typing import NDArray

from ..missions.model import LandingMode, TakeoffMode, Waypoint, WaypointType
from ..missions.names import Planner, SightCorridor, SightTurn
from ..terrain.obstacles import convex_pieces
from ..terrain.world import World
from .contour_speed import climb_bound_fps
from .free_region import free_region, sight_region
from .local_goal import (
    LocalGoal,
    Route,
    approach_speed_fps,
    contour_local_goal,
    ctg_local_goal,
    sight_local_goal,
    stopping_speed_fps,
    straight_local_goal,
)
from .milp.baseline import Face, building_faces, polygon_faces, zone_faces
from .phases import Phases
from .tasks import ContourTask, Corridor, GoTask, NoTask, Task, ThroughTask
from .vehicle import NE, POS, VNE, E, N, U, VehicleModel, vehicle_lag_s


@dataclass(frozen=True)
class MapRequest:
    """A CTG map the step needs: toward ``waypoint``, its window around ``from_ft``."""

    waypoint: str
    from_ft: NDArray | None
    reason: str


class OffWindow:
    """The vehicle is outside the CTG map's window: map again from where it is."""


OFF_WINDOW = OffWindow()


def map_requests(world: World, phases: Phases, xp: NDArray) -> list[MapRequest]:
    """Maps to compute ahead (when missing): the fast take-off's first leg; the next
    leg's (types 5, 6, 7) within ``next_map_distance_ft`` of the current goal."""
    m, p = world.mission, phases.p
    if p.phase == "takeoff":
        if m.takeoff == TakeoffMode.FAST and m.waypoints and m.waypoints[0].type.uses_ctg:
            return [MapRequest(m.waypoints[0].name, None, "fast take-off: first leg")]
        return []
    wp = phases.current(world) if p.phase == "leg" else None
    nxt = phases.next_waypoint(world) if wp is not None else None
    if wp is None or nxt is None or not nxt.type.uses_ctg or wp.type.hover:
        return []
    target = world.position_ft(wp)
    if float(np.linalg.norm(xp[NE] - target[NE])) <= m.params.guidance.next_map_distance_ft:
        return [MapRequest(nxt.name, target, f"next map, near {wp.name}")]
    return []


def leg_map(world: World, phases: Phases) -> str | None:
    """The waypoint whose CTG map the current leg flies on (urban and terrain types)."""
    wp = phases.current(world) if phases.p.phase == "leg" else None
    return wp.name if wp is not None and wp.type.uses_ctg else None


def build_task(world: World, phases: Phases, xp: NDArray, vehicle: VehicleModel,
               ctg: Route | None = None, sight: bool = False) -> Task | NoTask | OffWindow:
    """The task of the step flown from the predicted state ``xp``.

    ``ctg`` is the map of :func:`leg_map` (None on other legs); ``sight`` picks
    the farthest-point-in-sight rule instead of the thesis's free disc. In wind the
    speed bound keeps the airspeed within the limit along the direction of motion
    (:meth:`.VehicleModel.ground_speed_cap_fps`, beyond the thesis).
    """
    task = _phase_task(world, phases, xp, vehicle, ctg, sight)
    cap = vehicle.ground_speed_cap_fps(world.mission.params.simulation.drag_per_s, _heading(xp))
    if cap < vehicle.max_speed_h_fps and isinstance(task, (GoTask, ThroughTask, ContourTask)):
        return replace(task, max_speed_fps=min(task.max_speed_fps, cap))
    return task


def _phase_task(world: World, phases: Phases, xp: NDArray, vehicle: VehicleModel,
                ctg: Route | None, sight: bool) -> Task | NoTask | OffWindow:
    g = world.mission.params.guidance
    phase = phases.p.phase
    if phase == "hold":
        # brake where it is (the goal moves with the vehicle until it is at rest), then
        # hold that point
        goal = xp[POS] if phases.p.hold_ft is None else phases.p.hold_ft
        return GoTask(np.array(goal, float), vehicle.vlim_fps, g.hover_margin_h_ft,
                      g.hover_margin_z_ft, True)
    if phase == "takeoff":
        return _takeoff_task(world, phases, vehicle)
    if phase == "landing":
        return _landing_task(world, phases, xp, vehicle)
    wp = phases.current(world)
    if wp is None:       # done: stay where we are
        return GoTask(np.array(xp[POS]), vehicle.vlim_fps, g.hover_margin_h_ft,
                      g.hover_margin_z_ft, True)
    margins = (g.hover_margin_h_ft, g.hover_margin_z_ft) if wp.type.hover else \
        (g.transition_margin_h_ft, g.transition_margin_z_ft)
    task = _leg_task(world, phases, wp, xp, vehicle, margins, ctg, sight)
    nxt = phases.next_waypoint(world)
    if wp.type.hover or nxt is None or nxt.type.environment != "contour" or \
            not isinstance(task, (GoTask, ThroughTask, ContourTask)):
        return task
    return replace(task, max_speed_fps=min(task.max_speed_fps,
                                           _handover_speed_fps(world, wp, nxt, xp, vehicle)))


def _leg_task(world: World, phases: Phases, wp: Waypoint, xp: NDArray, vehicle: VehicleModel,
              margins: tuple[float, float], ctg: Route | None, sight: bool
              ) -> Task | NoTask | OffWindow:
    env = wp.type.environment
    if env == "simple":
        return _simple_task(world, phases, wp, xp, vehicle, margins)
    if env == "contour":
        return _contour_task(world, wp, xp, vehicle, margins)
    if ctg is None and env == "urban" and world.mission.params.guidance.planner == Planner.OBSTACLE_MILP:
        return _obstacle_task(world, wp, xp, vehicle, margins)
    if ctg is None:
        raise ValueError(f"the leg to {wp.name} needs its CTG map")
    return _ctg_task(world, wp, xp, vehicle, margins, ctg, sight)


def _handover_speed_fps(world: World, wp: Waypoint, nxt: Waypoint, xp: NDArray,
                        vehicle: VehicleModel) -> float:
    """Toward a transition waypoint whose next leg is a contour leg: the speed from which
    the vehicle can still brake (at ``guidance.brake_accel_fps2``) to the speed at which
    that leg's climbs can be flown from the waypoint (:func:`.contour_speed.climb_bound_fps` on the
    band's lower edge, level there; a descent into the band is not a danger). Without
    it a transition is passed at full speed into the next leg's ridge, whose bound
    only starts to act once the vehicle is past the waypoint."""
    g = world.mission.params.guidance
    at, target = world.position_ft(wp), world.position_ft(nxt)
    state = np.zeros(len(xp))
    state[POS] = at
    height = float(target[2] - world.terrain.height_ft(nxt.north_ft, nxt.east_ft))
    v_next = min(climb_bound_fps(world, state, target, height, vehicle, climbs_only=True),
                 vehicle.max_speed_h_fps)
    remaining = float(np.linalg.norm(at[NE] - xp[NE]))
    brake = vehicle.braking_fps2(g.brake_accel_fps2, _heading(xp))
    return float(np.sqrt(v_next * v_next + 2.0 * brake * remaining))


def _heading(xp: NDArray, min_speed_fps: float = 5.0) -> NDArray | None:
    """The horizontal direction of motion (None below ``min_speed_fps``): the braking of
    the speed bounds counts the wind's push along and across it."""
    v = xp[VNE]
    speed = float(np.hypot(v[0], v[1]))
    return None if speed < min_speed_fps else v / speed


def _reach_ft(world: World, vehicle: VehicleModel) -> float:
    m = world.mission.params.milp
    return m.horizon_steps * m.step_s * vehicle.max_speed_h_fps


def _simple_task(world: World, phases: Phases, wp: Waypoint, xp: NDArray,
                 vehicle: VehicleModel, margins: tuple[float, float]) -> Task:
    g, target = world.mission.params.guidance, world.position_ft(wp)
    nxt = phases.next_waypoint(world)
    if wp.type == WaypointType.SIMPLE_TRANSITION and nxt is not None:
        goals = np.array([target, world.position_ft(nxt)])
        route = float(np.linalg.norm(goals[0] - xp[POS]) + np.linalg.norm(goals[1] - goals[0]))
        # eq. 3.21 rewards only the second arrival: with the second waypoint beyond the
        # horizon's reach every plan passes the first "later", and the closed loop
        # never gets there; then fly to the first alone (and pass it)
        if route <= _reach_ft(world, vehicle):
            return ThroughTask(goals, vehicle.speed_limit_fps(route), *margins)
    lg = straight_local_goal(xp[POS], target, vehicle.speed_limit_fps)
    brake = vehicle.braking_fps2(g.brake_accel_fps2, _heading(xp))
    bound = approach_speed_fps(lg.remaining_ft, brake,
                               vehicle.speed_limit_fps) if wp.type.hover else lg.max_speed_fps
    return GoTask(lg.goal_ft, bound, *margins, wp.type.hover)


def _ctg_task(world: World, wp: Waypoint, xp: NDArray, vehicle: VehicleModel,
              margins: tuple[float, float], ctg: Route, sight: bool) -> Task | NoTask | OffWindow:
    g, c = world.mission.params.guidance, world.mission.params.ctg
    lgp = world.mission.params.local_goal
    reach = _reach_ft(world, vehicle)
    heading = _heading(xp)
    sight_brake, brake = (vehicle.braking_fps2(lgp.brake_accel_fps2, heading),
                          vehicle.braking_fps2(g.brake_accel_fps2, heading))
    if sight:
        lg = sight_local_goal(ctg, ctg.env, xp[POS], reach, vehicle.speed_limit_fps, c.clearance_ft,
                              c.terrain_clearance_ft, brake_accel_fps2=sight_brake,
                              lag_s=vehicle_lag_s(vehicle, vertical=False),
                              straight_tolerance_ft=lgp.straight_tolerance_ft,
                              climb=(vehicle.max_speed_z_fps, vehicle.max_speed_h_fps,
                                     vehicle_lag_s(vehicle, vertical=True)),
                              beyond=lgp.turn == SightTurn.THROUGH and lgp.corridor == SightCorridor.REGION
                              and wp.type.environment == "urban")
    else:
        lg = ctg_local_goal(ctg, ctg.env, xp[POS], reach, vehicle.speed_limit_fps,
                            c.clearance_ft, c.terrain_clearance_ft)
    if lg is None:
        return OFF_WINDOW
    bound = lg.max_speed_fps
    if wp.type.hover and sight:
        bound = min(bound, stopping_speed_fps(lg.remaining_ft, sight_brake,
                                              vehicle_lag_s(vehicle, vertical=False)))
    elif wp.type.hover:
        bound = min(bound, approach_speed_fps(lg.remaining_ft, brake, vehicle.speed_limit_fps))
    corridor = None
    if sight and lgp.corridor == SightCorridor.LINE:
        corridor = sight_corridor(ctg, xp, lg.goal_ft, c.clearance_ft)
    elif sight and lgp.corridor == SightCorridor.REGION:
        # with a sensor, a sighting can turn the route away from the way the vehicle flies:
        # the region then holds its stop (in a city known from the start, not: see there)
        corridor = sight_region(ctg.env, xp, lg, reach, c.clearance_ft, vehicle, sight_brake, heading,
                                world.mission.sensor is not None)
    # a hover waypoint past the turn is approached as before: a plan that brakes and
    # turns at once overshot it (u_trap: 16 ft past, 2 s lost); and a goal past the turn
    # that pulls away from the turn (the vehicle stopped beside the block the route turns
    # round) would hold the plan where it is: the turn is aimed at first
    if lg.beyond_ft is not None and not (lg.beyond_final and wp.type.hover) \
            and float((lg.goal_ft[:2] - xp[NE]) @ (lg.beyond_ft[:2] - xp[NE])) >= 0.0:
        return _turn_task(world, wp, margins, ctg, lg, corridor, reach)
    if lg.final:
        return GoTask(lg.goal_ft, bound, *margins, wp.type.hover, corridor=corridor)
    return GoTask(lg.goal_ft, bound, g.hover_margin_h_ft, g.hover_margin_z_ft, False,
                  corridor=corridor)


def _turn_task(world: World, wp: Waypoint, margins: tuple[float, float], ctg: Route,
               lg: LocalGoal, corridor: Corridor | None, reach: float) -> GoTask:
    """``local_goal.turn: through``: aim past the turn at ``lg.beyond_ft``, the plan kept in the
    sight line's free region and then in the free region of the way on from the turn."""
    g, c = world.mission.params.guidance, world.mission.params.ctg
    assert lg.beyond_ft is not None
    after = free_region(ctg.env, lg.goal_ft, lg.beyond_ft, reach, c.clearance_ft)
    after = after if after is not None else Corridor(np.zeros((0, 2)), np.zeros(0))
    # past the turn: the waypoint itself (a transition) or a local goal
    mh, mz = margins if lg.beyond_final else (g.hover_margin_h_ft, g.hover_margin_z_ft)
    return GoTask(_over_floor(lg.beyond_ft, lg.goal_ft, corridor), lg.beyond_speed_fps, mh, mz,
                  False, corridor=corridor, corridor_after=(after,))


def _over_floor(beyond_ft: NDArray, turn_ft: NDArray, corridor: Corridor | None) -> NDArray:
    """The goal past a turn, raised to the height the sight line's floor keeps at the turn.

    Beyond the thesis: where the way to the turn climbs over a roof the goal past it lies
    below, the altitude error (eq. (2.27)) toward the lower goal would make a plan
    rather fly away from the turn, where the floor is lower; the plan after the turn
    aims lower again."""
    if corridor is None or corridor.floor is None:
        return beyond_ft
    c, off = corridor.floor
    floor_at_turn = float(np.asarray(c, float)[:2] @ np.asarray(turn_ft, float)[:2] - off)
    out = np.array(beyond_ft, float)
    out[2] = max(out[2], min(floor_at_turn, float(turn_ft[2])))
    return out


def _obstacle_task(world: World, wp: Waypoint, xp: NDArray, vehicle: VehicleModel,
                   margins: tuple[float, float]) -> Task:
    """``guidance.planner: obstacle-milp`` (thesis eqs. 1.41-1.47, the alternative the CTG map
    replaces): straight for the waypoint, the buildings and zones within the horizon's reach
    in the MILP as faces grown by the CTG clearance, one binary per face and step."""
    g, c = world.mission.params.guidance, world.mission.params.ctg
    target = world.position_ft(wp)
    lg = straight_local_goal(xp[POS], target, vehicle.speed_limit_fps)
    brake = vehicle.braking_fps2(g.brake_accel_fps2, _heading(xp))
    bound = approach_speed_fps(lg.remaining_ft, brake,
                               vehicle.speed_limit_fps) if wp.type.hover else lg.max_speed_fps
    return GoTask(lg.goal_ft, bound, *margins, wp.type.hover,
                  obstacles=obstacles_within(world, xp, _reach_ft(world, vehicle), c.clearance_ft))


def obstacles_within(world: World, xp: NDArray, reach_ft: float, clearance_ft: float
                     ) -> tuple[tuple[Face, ...], ...]:
    """The faces (grown by ``clearance_ft``) of every building and zone whose footprint lies
    within ``reach_ft`` of the predicted position, horizontally; the operating area's
    outside within that reach as convex pieces (its triangles), each an obstacle of its own."""
    m, env = world.mission, world.env
    here = shapely.Point(float(xp[N]), float(xp[E]))
    out = []
    for k, (fp, top) in enumerate(zip(env.footprints, env.tops_ft)):
        if fp.distance(here) > reach_ft:
            continue
        if k >= len(m.buildings) + len(m.no_fly_zones):       # the operating area's outside
            near = fp.intersection(here.buffer(reach_ft + clearance_ft, quad_segs=2))
            out += [tuple(Face(f.normal, f.offset + clearance_ft) for f in polygon_faces(piece))
                    for piece in convex_pieces(near) if piece.area > 1e-6]
            continue
        faces = (building_faces(m.buildings[k], float(top) - m.buildings[k].height_ft)
                 if k < len(m.buildings) else zone_faces(m.no_fly_zones[k - len(m.buildings)]))
        out.append(tuple(Face(f.normal, f.offset + clearance_ft) for f in faces))
    return tuple(out)


def sight_corridor(ctg: Route, xp: NDArray, goal_ft: NDArray, clearance_ft: float) -> Corridor | None:
    """The free rectangle around the sight line from the predicted position to the goal:
    its half-width the line's distance to the nearest obstacle less the clearance."""
    ab = np.asarray(goal_ft, float)[NE] - xp[NE]
    length = float(np.linalg.norm(ab))
    if length < 1e-6:
        return None
    free = ctg.env.segment_distance_ft(xp[POS], goal_ft, clearance_ft)
    if not np.isfinite(free):
        return None
    return Corridor.band(xp[NE].copy(), ab / length, max(free - clearance_ft, 0.0))


def no_route(wp_name: str, xp: NDArray) -> NoTask:
    return NoTask(f"no route on the CTG map of {wp_name} from north {xp[N]:.0f} ft, "
                  f"east {xp[E]:.0f} ft, alt {xp[U]:.0f} ft")


def _takeoff_task(world: World, phases: Phases, vehicle: VehicleModel) -> Task:
    m, tp, g = world.mission, world.mission.params.takeoff, world.mission.params.guidance
    fast = m.takeoff == TakeoffMode.FAST
    climb, height = (tp.fast_climb_fps, tp.fast_height_ft) if fast else \
        (tp.normal_climb_fps, tp.normal_height_ft)
    start = phases.start_ft
    goal = np.array([start[0], start[1], phases.start_ground_ft + height])
    if fast:     # aim past the transition height so that the climb does not slow down
        goal[2] += 2 * g.hover_margin_z_ft
    return GoTask(goal, vehicle.vlim_fps, g.hover_margin_h_ft, g.hover_margin_z_ft, True,
                  (vehicle.min_speed_z_fps, climb))


def _landing_task(world: World, phases: Phases, xp: NDArray, vehicle: VehicleModel) -> Task:
    m, lp, g = world.mission, world.mission.params.landing, world.mission.params.guidance
    fast = m.landing == LandingMode.FAST
    wp = m.waypoints[-1]
    ground = float(world.terrain.height_ft(wp.north_ft, wp.east_ft))
    st = phases.p.stage
    descent = lp.fast_descent_fps if fast else lp.descent_fps
    climb = lp.fast_climb_back_fps if fast else lp.climb_back_fps
    if st == "approach":
        height = lp.fast_approach_height_ft if fast else lp.approach_height_ft
        goal = np.array([wp.north_ft, wp.east_ft, ground + height])
        d = float(np.linalg.norm(goal - xp[POS]))
        return GoTask(goal, vehicle.speed_limit_fps(d), g.hover_margin_h_ft,
                      g.hover_margin_z_ft, True)
    height, rate = {"descend": (lp.recentre_top_ft, (-descent, vehicle.max_speed_z_fps)),
                    "recentre": (max(xp[U] - ground, lp.final_height_ft), (-0.1, 0.1)),
                    "low": (lp.final_height_ft, (-descent, vehicle.max_speed_z_fps)),
                    "climb_back": (lp.climb_back_height_ft, (-descent, climb)),
                    "final": (0.0, (-lp.final_descent_fps, vehicle.max_speed_z_fps))}[st]
    goal = np.array([wp.north_ft, wp.east_ft, ground + height])
    return GoTask(goal, vehicle.vlim_fps, 1.0, 0.25, True, rate)


def _contour_task(world: World, wp: Waypoint, xp: NDArray, vehicle: VehicleModel,
                  margins: tuple[float, float]) -> Task | NoTask:
    g, target = world.mission.params.guidance, world.position_ft(wp)
    cp, lgp = world.mission.params.contour, world.mission.params.local_goal
    height = float(target[2] - world.terrain.height_ft(wp.north_ft, wp.east_ft))
    dist = float(np.linalg.norm(xp[NE] - target[NE]))
    if dist <= 2 * g.hover_margin_h_ft:      # at the waypoint: no plane to fly in
        return GoTask(target, vehicle.speed_limit_fps(dist), *margins, wp.type.hover)
    ne, final = contour_local_goal(xp, target[NE], cp.lookahead_ft)
    d = (ne - xp[NE]) / np.linalg.norm(ne - xp[NE])
    w_goal = float(np.linalg.norm(ne - xp[NE]))
    n = max(int(np.ceil(w_goal / cp.sample_ft)), 1)
    w = np.linspace(0.0, w_goal, n + 1)
    pts = xp[NE] + np.outer(w, d)
    ground = world.terrain.height_ft(pts[:, 0], pts[:, 1], strict=False)
    if np.isnan(ground).any():
        return NoTask(f"terrain unknown along the contour line to {wp.name}")
    mh, mz = margins if final else (g.hover_margin_h_ft, g.hover_margin_z_ft)
    bound = min(vehicle.speed_limit_fps(w_goal), climb_bound_fps(world, xp, target, height, vehicle))
    if wp.type.hover:      # braking into the hover as the sight rule's approach does
        brake = vehicle.braking_fps2(lgp.brake_accel_fps2, _heading(xp))
        bound = min(bound, stopping_speed_fps(dist, brake,
                                              vehicle_lag_s(vehicle, vertical=False)))
    damp = drift_rise_ft(world, xp, d, w, ground, vehicle) > cp.margin_minus_ft
    return ContourTask(origin_ne_ft=xp[NE].copy(), direction_ne=d, goal_w_ft=w_goal, w_ft=w,
                       ground_ft=ground, height_ft=height,
                       margin_plus_ft=cp.margin_plus_ft, margin_minus_ft=cp.margin_minus_ft,
                       max_segments=cp.max_segments, max_speed_fps=bound,
                       margin_w_ft=mh, margin_z_ft=mz, stay=final and wp.type.hover,
                       cross_gain_per_s=cp.cross_gain_per_s,
                       center_weight=cp.center_weight,
                       plane_keep_fps2=cp.brake_accel_fps2, damp_first=damp)


def drift_rise_ft(world: World, xp: NDArray, d: NDArray, w_ft: NDArray, ground_ft: NDArray,
                  vehicle: VehicleModel) -> float:
    """How much higher the ground gets under an undamped motion across the contour plane.

    Over the horizon the vehicle is predicted to keep its speed along the plane and across
    it (with the estimated push across it): the most the ground under that drift rises
    above the plane's profile at the same distance along. A rise past the band's lower
    margin means the plane's profile does not see the ground the vehicle is flying to
    (a transition passed at speed into a leg that turns: 71-85 ft/s across Jacksboro's W4
    plane in wind, 115 ft into the ground); the damping across the plane then goes first.
    """
    c = np.array([-d[1], d[0]])
    t = np.arange(1, world.mission.params.milp.horizon_steps + 1) * vehicle.dt_s
    along = np.clip(max(float(xp[VNE] @ d), 0.0) * t, 0.0, float(w_ft[-1]))
    across = float(xp[VNE] @ c) * t + 0.5 * float(vehicle.push_h_fps2 @ c) * t * t
    pts = xp[NE] + np.outer(along, d) + np.outer(across, c)
    under = world.terrain.height_ft(pts[:, 0], pts[:, 1], strict=False)
    rise = under - np.interp(along, w_ft, ground_ft)
    return float(np.nanmax(rise, initial=0.0))
