"""The mission sequencer (thesis §4.3.2): one state machine over take-off, legs, landing.

Phases: ``takeoff`` -> ``leg`` (one per waypoint, by type) -> ``landing``
(stages approach, descend, recentre, low, climb_back, final) -> ``done``;
``hold`` while the planner is stopped. :meth:`Sequencer.advance` moves the
machine on the measured state (arrivals, landing stages, touchdown);
:meth:`Sequencer.task` turns the predicted state into the step's task:

- types 0, 3 (simple): straight to the waypoint; type 3 passes it on the way
  to the next one (multi-waypoint MILP);
- types 1, 6 (urban) and 2, 7 (terrain): the local waypoint on the CTG map
  (§2.4.1); types 5, 6, 7 compute the next map when within
  ``next_map_distance_ft`` of the goal;
- types 4, 5 (contour): the local goal up to ``contour_lookahead_ft`` ahead,
  terrain fit then contour MILP at the waypoint's height above the ground;
- hover types end at rest inside the hover margins (``stay``); transition
  types are passed inside the larger transition margins.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..missions.model import LandingMode, TakeoffMode, Waypoint, WaypointType
from ..missions.params import GuidanceParams
from ..terrain.world import World
from .ctg_cache import CtgCache
from .events import Change
from .guidance import ContourTask, GoTask, Task, ThroughTask
from .local_goal import (
    approach_speed_fps,
    contour_local_goal,
    ctg_local_goal,
    sight_local_goal,
    stopping_speed_fps,
    straight_local_goal,
)
from .vehicle import VehicleModel


@dataclass(frozen=True)
class Transition:
    """A change of phase, for the log: arrivals, landing stages, touchdown."""

    kind: str              # arrival | phase | touchdown
    name: str              # waypoint name or phase/stage
    detail: str = ""


@dataclass(frozen=True)
class NoTask:
    """The step has nothing the MILP can do (no CTG route): a planning failure."""

    reason: str


@dataclass
class Progress:
    phase: str = "leg"
    index: int = 0
    stage: str = ""
    hold_ft: NDArray | None = None
    resume: tuple[str, int, str] | None = None
    transitions: list[Transition] = field(default_factory=list)


class Sequencer:
    def __init__(self, world: World, cache: CtgCache) -> None:
        m = world.mission
        self.cache = cache
        self.start_ft = world.position_ft(m.start)
        self.start_ground_ft = float(world.terrain.height_ft(m.start.north_ft, m.start.east_ft))
        self.p = Progress(phase="takeoff" if m.takeoff != TakeoffMode.NONE else "leg")
        self.disturbance = 0.0       # decaying peak of the one-step prediction error (auto rule)

    # -- the state machine, on the measured state ------------------------------------------
    @property
    def done(self) -> bool:
        return self.p.phase == "done"

    @property
    def phase(self) -> str:
        return self.p.phase + (f":{self.p.stage}" if self.p.stage else "")

    @property
    def leg_index(self) -> int | None:
        """The waypoint being flown to (take-off counts as part of the first leg)."""
        return {"takeoff": 0, "leg": self.p.index}.get(self.p.phase)

    def current(self, world: World) -> Waypoint | None:
        wps = world.mission.waypoints
        return wps[self.p.index] if self.p.phase == "leg" and self.p.index < len(wps) else None

    def describe(self, world: World, x: NDArray) -> str:
        """Where the mission stands at state ``x``, for a message (a time-out's reason)."""
        wps = world.mission.waypoints
        if self.p.phase not in ("leg", "landing") or not wps:
            return f"in {self.phase}"
        wp = wps[min(self.p.index, len(wps) - 1)]
        target = world.position_ft(wp)
        dh, dz = float(np.linalg.norm(x[:2] - target[:2])), float(x[2] - target[2])
        where = f"on the leg to {wp.name}" if self.p.phase == "leg" else f"in {self.phase}"
        return (f"{where}: {dh:.1f} ft off horizontally, {dz:+.1f} ft vertically, "
                f"{float(np.linalg.norm(x[3:6])):.1f} ft/s (at rest below "
                f"{world.mission.params.guidance.rest_speed_fps:g} ft/s)")

    def advance(self, world: World, x: NDArray, recent: NDArray | None = None) -> list[Transition]:
        """Move on, on the measured state ``x`` (and ``recent`` truth samples, (n, 9), for
        transition waypoints passed at speed between two planning steps)."""
        self.p.transitions = []
        if self.p.phase == "takeoff":
            self._advance_takeoff(world, x)
        elif self.p.phase == "leg":
            self._advance_leg(world, x, recent)
        elif self.p.phase == "landing":
            self._advance_landing(world, x)
        return self.p.transitions

    def _note(self, kind: str, name: str, detail: str = "") -> None:
        self.p.transitions.append(Transition(kind, name, detail))

    def _advance_takeoff(self, world: World, x: NDArray) -> None:
        m, tp = world.mission, world.mission.params.takeoff
        agl = x[2] - self.start_ground_ft
        if m.takeoff == TakeoffMode.FAST:
            if agl >= tp.fast_height_ft - 1.0:
                self._next_leg(world, 0, "take-off (fast) complete")
        elif abs(agl - tp.normal_height_ft) <= m.params.guidance.hover_margin_z_ft and _at_rest(
                x, m.params.guidance.rest_speed_fps):
            self._next_leg(world, 0, "take-off complete")

    def _next_leg(self, world: World, index: int, detail: str) -> None:
        self.p.phase, self.p.index, self.p.stage = "leg", index, ""
        self._note("phase", "leg", detail)
        if index >= len(world.mission.waypoints):
            self._finish(world)

    def _finish(self, world: World) -> None:
        if world.mission.landing != LandingMode.NONE and world.mission.waypoints:
            self.p.phase, self.p.stage = "landing", "approach"
            self.p.index = len(world.mission.waypoints) - 1
            self._note("phase", "landing:approach")
        else:
            self.p.phase, self.p.stage = "done", ""
            self._note("phase", "done", "mission complete")

    def _advance_leg(self, world: World, x: NDArray, recent: NDArray | None) -> None:
        wp = self.current(world)
        if wp is None:
            self._finish(world)
            return
        g = world.mission.params.guidance
        target = world.position_ft(wp)
        dh, dz = float(np.linalg.norm(x[:2] - target[:2])), abs(float(x[2] - target[2]))
        if wp.type.hover:
            arrived = dh <= g.hover_margin_h_ft and dz <= g.hover_margin_z_ft and _at_rest(
                x, g.rest_speed_fps)
        else:
            pts = x[None, :3] if recent is None else np.vstack([recent[:, :3], x[None, :3]])
            inside = (np.linalg.norm(pts[:, :2] - target[:2], axis=1) <= g.transition_margin_h_ft) \
                & (np.abs(pts[:, 2] - target[2]) <= g.transition_margin_z_ft)
            arrived = bool(inside.any())
        if arrived:
            self._note("arrival", wp.name, f"type {int(wp.type)}, {dh:.1f} ft off, "
                       f"{float(np.linalg.norm(x[3:5])):.1f} ft/s")
            self.p.index += 1
            if self.p.index >= len(world.mission.waypoints):
                self._finish(world)

    def _advance_landing(self, world: World, x: NDArray) -> None:
        lp, st = world.mission.params.landing, self.p.stage
        wp = world.mission.waypoints[-1]
        ground = float(world.terrain.height_ft(wp.north_ft, wp.east_ft))
        agl, radial = float(x[2] - ground), float(np.hypot(x[0] - wp.north_ft, x[1] - wp.east_ft))
        g = world.mission.params.guidance
        approach = lp.fast_approach_height_ft if world.mission.landing == LandingMode.FAST \
            else lp.approach_height_ft
        new = st
        if st == "approach" and radial <= g.hover_margin_h_ft and abs(agl - approach) <= \
                g.hover_margin_z_ft and _at_rest(x, g.rest_speed_fps):
            new = "descend"
        elif st in ("descend", "recentre") and agl <= lp.recentre_top_ft + 1.0:
            new = "low" if radial <= lp.recentre_radius_ft else "recentre"
        elif st == "low" and agl <= lp.final_height_ft + 0.5:
            new = "final"
        elif st == "low" and radial > lp.recentre_radius_ft:
            new = "climb_back"
        elif st == "climb_back" and agl >= lp.climb_back_height_ft - 1.0:
            new = "descend"
        elif st == "final" and agl <= 0.5:
            self.p.phase, self.p.stage = "done", ""
            self._note("touchdown", wp.name, f"{radial:.1f} ft from the waypoint")
            return
        if new != st:
            self.p.stage = new
            self._note("phase", f"landing:{new}", f"{agl:.1f} ft AGL, {radial:.1f} ft off")

    # -- events ------------------------------------------------------------------------------
    def on_change(self, world: World, change: Change, x: NDArray) -> None:
        if change.inserted_at is not None and change.inserted_at < self.p.index:
            self.p.index += 1
        if change.deleted_at is not None and change.deleted_at < self.p.index:
            self.p.index -= 1
        if change.stop and self.p.phase != "hold":
            self.p.resume = (self.p.phase, self.p.index, self.p.stage)
            self.p.phase, self.p.stage, self.p.hold_ft = "hold", "", None
        if change.launch and self.p.phase == "hold" and self.p.resume is not None:
            self.p.phase, self.p.index, self.p.stage = self.p.resume
            self.p.resume = None
        if self.p.phase == "leg" and self.p.index >= len(world.mission.waypoints):
            self._finish(world)

    # -- the step's task, on the predicted state ---------------------------------------------
    def task(self, world: World, xp: NDArray, vehicle: VehicleModel) -> Task | NoTask:
        m = world.mission
        g, h = m.params.guidance, m.params.milp.horizon_steps * m.params.milp.step_s
        if self.p.phase == "hold":
            # brake where it is (the goal moves with the vehicle until it is at rest), then
            # hold that point
            if self.p.hold_ft is None and _at_rest(xp, g.rest_speed_fps):
                self.p.hold_ft = np.array(xp[:3], float)
            goal = xp[:3] if self.p.hold_ft is None else self.p.hold_ft
            return GoTask(np.array(goal, float), vehicle.vlim_fps, g.hover_margin_h_ft,
                          g.hover_margin_z_ft, True)
        if self.p.phase == "takeoff":
            return self._takeoff_task(world, vehicle)
        if self.p.phase == "landing":
            return self._landing_task(world, xp, vehicle)
        wp = self.current(world)
        if wp is None:       # done: stay where we are
            return GoTask(np.array(xp[:3]), vehicle.vlim_fps, g.hover_margin_h_ft,
                          g.hover_margin_z_ft, True)
        target = world.position_ft(wp)
        self._precompute(world, wp, xp, target)
        reach = h * vehicle.max_speed_h_fps
        env = wp.type.environment
        margins = (g.hover_margin_h_ft, g.hover_margin_z_ft) if wp.type.hover else \
            (g.transition_margin_h_ft, g.transition_margin_z_ft)
        if env == "simple":
            nxt = self._next_waypoint(world)
            if wp.type == WaypointType.SIMPLE_TRANSITION and nxt is not None:
                goals = np.array([target, world.position_ft(nxt)])
                route = float(np.linalg.norm(goals[0] - xp[:3]) + np.linalg.norm(goals[1] - goals[0]))
                # eq. 3.21 rewards only the second arrival: with the second waypoint beyond the
                # horizon's reach every plan passes the first "later", and the closed loop
                # never gets there; then fly to the first alone (and pass it)
                if route <= reach:
                    return ThroughTask(goals, vehicle.speed_limit_fps(route), *margins)
            lg = straight_local_goal(xp[:3], target, vehicle.speed_limit_fps)
            bound = approach_speed_fps(lg.remaining_ft, g.brake_accel_fps2,
                                       vehicle.speed_limit_fps) if wp.type.hover else lg.max_speed_fps
            return GoTask(lg.goal_ft, bound, *margins, wp.type.hover)
        if env == "contour":
            return self._contour_task(world, wp, xp, target, margins, vehicle)
        ctg = self.cache.get(world, wp.name, xp[:3], "leg")
        c = m.params.ctg
        pick = self._local_goal_rule(g, vehicle)
        lg = pick(ctg, ctg.env, xp[:3], reach, vehicle.speed_limit_fps,
                  c.clearance_ft, c.terrain_clearance_ft)
        if lg is None:      # off the map's window (after a detour or an event): map again here
            self.cache.drop(world, wp.name)
            ctg = self.cache.get(world, wp.name, xp[:3], "vehicle outside the window")
            lg = pick(ctg, ctg.env, xp[:3], reach, vehicle.speed_limit_fps,
                      c.clearance_ft, c.terrain_clearance_ft)
        if lg is None:
            return NoTask(f"no route on the CTG map of {wp.name} from north {xp[0]:.0f} ft, "
                          f"east {xp[1]:.0f} ft, alt {xp[2]:.0f} ft")
        bound = lg.max_speed_fps
        if wp.type.hover and self._sight(g):
            bound = min(bound, stopping_speed_fps(lg.remaining_ft, g.sight_brake_accel_fps2,
                                                  vehicle_lag_s(vehicle, vertical=False)))
        elif wp.type.hover:
            bound = min(bound, approach_speed_fps(lg.remaining_ft, g.brake_accel_fps2,
                                                  vehicle.speed_limit_fps))
        if lg.final:
            return GoTask(lg.goal_ft, bound, *margins, wp.type.hover)
        return GoTask(lg.goal_ft, bound, g.hover_margin_h_ft, g.hover_margin_z_ft, False)

    def observe_prediction(self, predicted: NDArray, measured: NDArray) -> None:
        """The one-step prediction error, ft and ft/s (max of both): what the model misses.

        Kept as a peak decaying by half a step's worth per step, so one gust
        keeps ``auto`` on the free disc for a few seconds.
        """
        err = max(float(np.linalg.norm(measured[:3] - predicted[:3])),
                  float(np.linalg.norm(measured[3:6] - predicted[3:6])))
        self.disturbance = max(err, 0.8 * self.disturbance)

    def _sight(self, g: GuidanceParams) -> bool:
        return g.local_goal == "sight" or (
            g.local_goal == "auto" and self.disturbance <= g.sight_max_error)

    def _local_goal_rule(self, g: GuidanceParams, vehicle: VehicleModel):
        """``guidance.local_goal``: the thesis's free disc, or the farthest point in sight."""
        if not self._sight(g):
            return ctg_local_goal
        lag = vehicle_lag_s(vehicle, vertical=False)
        return lambda ctg, env, p, reach, sl, cl, tcl: sight_local_goal(
            ctg, env, p, reach, sl, cl, tcl, brake_accel_fps2=g.sight_brake_accel_fps2, lag_s=lag)

    def _next_waypoint(self, world: World) -> Waypoint | None:
        wps = world.mission.waypoints
        return wps[self.p.index + 1] if self.p.index + 1 < len(wps) else None

    def _precompute(self, world: World, wp: Waypoint, xp: NDArray, target: NDArray) -> None:
        """Types 5, 6, 7: the next map, when within next_map_distance_ft of the goal."""
        nxt = self._next_waypoint(world)
        g = world.mission.params.guidance
        if (nxt is not None and nxt.type.uses_ctg and not wp.type.hover
                and float(np.linalg.norm(xp[:2] - target[:2])) <= g.next_map_distance_ft
                and not self.cache.has(world, nxt.name)):
            self.cache.get(world, nxt.name, target, f"next map, near {wp.name}")

    def _takeoff_task(self, world: World, vehicle: VehicleModel) -> Task:
        m, tp, g = world.mission, world.mission.params.takeoff, world.mission.params.guidance
        fast = m.takeoff == TakeoffMode.FAST
        climb, height = (tp.fast_climb_fps, tp.fast_height_ft) if fast else \
            (tp.normal_climb_fps, tp.normal_height_ft)
        if fast and m.waypoints and m.waypoints[0].type.uses_ctg and not self.cache.has(
                world, m.waypoints[0].name):
            self.cache.get(world, m.waypoints[0].name, None, "fast take-off: first leg")
        goal = np.array([self.start_ft[0], self.start_ft[1], self.start_ground_ft + height])
        if fast:     # aim past the transition height so that the climb does not slow down
            goal[2] += 2 * g.hover_margin_z_ft
        return GoTask(goal, vehicle.vlim_fps, g.hover_margin_h_ft, g.hover_margin_z_ft, True,
                      (vehicle.min_speed_z_fps, climb))

    def _landing_task(self, world: World, xp: NDArray, vehicle: VehicleModel) -> Task:
        m, lp, g = world.mission, world.mission.params.landing, world.mission.params.guidance
        fast = m.landing == LandingMode.FAST
        wp = m.waypoints[-1]
        ground = float(world.terrain.height_ft(wp.north_ft, wp.east_ft))
        st = self.p.stage
        descent = lp.fast_descent_fps if fast else lp.descent_fps
        climb = lp.fast_climb_back_fps if fast else lp.climb_back_fps
        if st == "approach":
            height = lp.fast_approach_height_ft if fast else lp.approach_height_ft
            goal = np.array([wp.north_ft, wp.east_ft, ground + height])
            d = float(np.linalg.norm(goal - xp[:3]))
            return GoTask(goal, vehicle.speed_limit_fps(d), g.hover_margin_h_ft,
                          g.hover_margin_z_ft, True)
        height, rate = {"descend": (lp.recentre_top_ft, (-descent, vehicle.max_speed_z_fps)),
                        "recentre": (max(xp[2] - ground, lp.final_height_ft), (-0.1, 0.1)),
                        "low": (lp.final_height_ft, (-descent, vehicle.max_speed_z_fps)),
                        "climb_back": (lp.climb_back_height_ft, (-descent, climb)),
                        "final": (0.0, (-lp.final_descent_fps, vehicle.max_speed_z_fps))}[st]
        goal = np.array([wp.north_ft, wp.east_ft, ground + height])
        return GoTask(goal, vehicle.vlim_fps, 1.0, 0.25, True, rate)

    def _contour_task(self, world: World, wp: Waypoint, xp: NDArray, target: NDArray,
                      margins: tuple[float, float], vehicle: VehicleModel) -> Task | NoTask:
        g = world.mission.params.guidance
        height = float(target[2] - world.terrain.height_ft(wp.north_ft, wp.east_ft))
        dist = float(np.linalg.norm(xp[:2] - target[:2]))
        if dist <= 2 * g.hover_margin_h_ft:      # at the waypoint: no plane to fly in
            return GoTask(target, vehicle.speed_limit_fps(dist), *margins, wp.type.hover)
        ne, final = contour_local_goal(xp, target[:2], g.contour_lookahead_ft)
        d = (ne - xp[:2]) / np.linalg.norm(ne - xp[:2])
        w_goal = float(np.linalg.norm(ne - xp[:2]))
        n = max(int(np.ceil(w_goal / g.contour_sample_ft)), 1)
        w = np.linspace(0.0, w_goal, n + 1)
        pts = xp[:2] + np.outer(w, d)
        ground = world.terrain.height_ft(pts[:, 0], pts[:, 1], strict=False)
        if np.isnan(ground).any():
            return NoTask(f"terrain unknown along the contour line to {wp.name}")
        mh, mz = margins if final else (g.hover_margin_h_ft, g.hover_margin_z_ft)
        bound = min(vehicle.speed_limit_fps(w_goal),
                    self._climb_bound_fps(world, xp, target, height, vehicle))
        if wp.type.hover:
            bound = min(bound, approach_speed_fps(dist, g.brake_accel_fps2, vehicle.speed_limit_fps))
        return ContourTask(xp[:2].copy(), d, w_goal, w, ground, height,
                           g.contour_margin_plus_ft, g.contour_margin_minus_ft,
                           g.contour_max_segments, bound, mh, mz,
                           final and wp.type.hover, g.contour_cross_gain_per_s,
                           g.contour_center_weight)

    def _climb_bound_fps(self, world: World, xp: NDArray, target: NDArray, height: float,
                         vehicle: VehicleModel) -> float:
        """Contour: the speed at which the climb or descent ahead can still be flown.

        Every point at distance s ahead on the line (up to contour_slope_lookahead_ft)
        needs |dz| - margin of altitude change; at the vertical speed limit that
        takes (|dz| - margin) / vz, so the horizontal speed is at most
        s * vz / (|dz| - margin). The thesis's table alone lets the vehicle meet a
        valley or a ridge of the real DEM faster than it can follow it.
        """
        g = world.mission.params.guidance
        d = target[:2] - xp[:2]
        span = min(float(np.linalg.norm(d)), g.contour_slope_lookahead_ft)
        if span < g.contour_sample_ft:
            return np.inf
        s = np.arange(g.contour_sample_ft, span + 1e-9, g.contour_sample_ft)
        pts = xp[:2] + np.outer(s, d / np.linalg.norm(d))
        dz = world.terrain.height_ft(pts[:, 0], pts[:, 1], strict=False) + height - xp[2]
        use = g.contour_margin_use
        need = np.where(dz > 0, dz - use * g.contour_margin_plus_ft,
                        -dz - use * g.contour_margin_minus_ft)
        vz = np.where(dz > 0, vehicle.max_speed_z_fps, -vehicle.min_speed_z_fps)
        az = np.where(dz > 0, vehicle.max_accel_z_fps2, -vehicle.min_accel_z_fps2)
        ok = np.isfinite(need) & (need > 0)
        if not ok.any():
            return np.inf
        # the climb takes need / vz plus the time to reach vz at the vertical acceleration
        # limit (and the lag): the hard limits no longer let a plan catch up beyond them
        t_need = need[ok] / vz[ok] + vz[ok] / az[ok] + vehicle_lag_s(vehicle)
        return max(float(np.min(s[ok] / t_need)), g.contour_min_speed_fps)


def vehicle_lag_s(vehicle: VehicleModel, vertical: bool = True) -> float:
    """The vertical (or horizontal) command lag of the model, s (from its discrete pole)."""
    k = 3 * vehicle.axes - 1 if vertical else 2 * vehicle.axes
    alpha = float(vehicle.hover.a[k, k])
    return float(-vehicle.dt_s / np.log(alpha)) if 0 < alpha < 1 else 0.0


def _at_rest(x: NDArray, speed_fps: float) -> bool:
    return float(np.linalg.norm(x[3:5])) <= speed_fps and abs(float(x[5])) <= speed_fps
