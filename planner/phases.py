"""The mission's phases (thesis §4.3.2): one state machine over take-off, legs, landing.

Phases: ``takeoff`` -> ``leg`` (one per waypoint, by type) -> ``landing``
(stages approach, descend, recentre, low, climb_back, final) -> ``done``;
``hold`` while the planner is stopped. :meth:`Phases.advance` moves the
machine on the measured state (arrivals, landing stages, touchdown) and
:meth:`Phases.on_change` on the events; nothing else changes it. What each
phase flies is the task builder's job (:mod:`.task_builder`), on the
predicted state:

- types 0, 3 (simple): straight to the waypoint; type 3 passes it on the way
  to the next one (multi-waypoint MILP);
- types 1, 6 (urban) and 2, 7 (terrain): the local waypoint on the CTG map
  (§2.4.1); types 5, 6, 7 compute the next map when within
  ``next_map_distance_ft`` of the goal;
- types 4, 5 (contour): the local goal up to ``contour.lookahead_ft`` ahead,
  terrain fit then contour MILP at the waypoint's height above the ground;
- hover types end at rest inside the hover margins (``stay``); transition
  types are passed inside the larger transition margins.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..missions.model import LandingMode, TakeoffMode, Waypoint
from ..terrain.world import World
from .events import Change
from .vehicle import NE, POS, VEL, VNE, VU, E, N, U


@dataclass(frozen=True)
class Transition:
    """A change of phase, for the log: arrivals, landing stages, touchdown."""

    kind: str              # arrival | phase | touchdown
    name: str              # waypoint name or phase/stage
    detail: str = ""


@dataclass
class PhaseState:
    phase: str = "leg"
    index: int = 0
    stage: str = ""
    hold_ft: NDArray | None = None
    resume: tuple[str, int, str] | None = None
    transitions: list[Transition] = field(default_factory=list)


class Phases:
    def __init__(self, world: World) -> None:
        m = world.mission
        self.start_ft = world.position_ft(m.start)
        self.start_ground_ft = float(world.terrain.height_ft(m.start.north_ft, m.start.east_ft))
        self.p = PhaseState(phase="takeoff" if m.takeoff != TakeoffMode.NONE else "leg")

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

    def behind(self, world: World) -> set[str]:
        """Names of the waypoints already flown and not flown to again later."""
        names = [w.name for w in world.mission.waypoints]
        i = {"takeoff": 0, "leg": self.p.index}.get(self.p.phase, len(names))
        return set(names[:i]) - set(names[i:])

    def describe(self, world: World, x: NDArray) -> str:
        """Where the mission stands at state ``x``, for a message (a time-out's reason)."""
        wps = world.mission.waypoints
        if self.p.phase not in ("leg", "landing") or not wps:
            return f"in {self.phase}"
        wp = wps[min(self.p.index, len(wps) - 1)]
        target = world.position_ft(wp)
        dh, dz = float(np.linalg.norm(x[NE] - target[NE])), float(x[U] - target[U])
        where = f"on the leg to {wp.name}" if self.p.phase == "leg" else f"in {self.phase}"
        return (f"{where}: {dh:.1f} ft off horizontally, {dz:+.1f} ft vertically, "
                f"{float(np.linalg.norm(x[VEL])):.1f} ft/s (at rest below "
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
        agl = x[U] - self.start_ground_ft
        if m.takeoff == TakeoffMode.FAST:
            if agl >= tp.fast_height_ft - 1.0:
                self._next_leg(world, 0, "take-off (fast) complete")
        elif abs(agl - tp.normal_height_ft) <= m.params.guidance.hover_margin_z_ft and at_rest(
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
        dh, dz = float(np.linalg.norm(x[NE] - target[NE])), abs(float(x[U] - target[U]))
        if wp.type.hover:
            arrived = dh <= g.hover_margin_h_ft and dz <= g.hover_margin_z_ft and at_rest(
                x, g.rest_speed_fps)
        else:
            pts = x[None, POS] if recent is None else np.vstack([recent[:, POS], x[None, POS]])
            inside = (np.linalg.norm(pts[:, NE] - target[NE], axis=1) <= g.transition_margin_h_ft) \
                & (np.abs(pts[:, U] - target[U]) <= g.transition_margin_z_ft)
            arrived = bool(inside.any())
        if arrived:
            self._note("arrival", wp.name, f"type {int(wp.type)}, {dh:.1f} ft off, "
                       f"{float(np.linalg.norm(x[VNE])):.1f} ft/s")
            self.p.index += 1
            if self.p.index >= len(world.mission.waypoints):
                self._finish(world)

    def _advance_landing(self, world: World, x: NDArray) -> None:
        lp, st = world.mission.params.landing, self.p.stage
        wp = world.mission.waypoints[-1]
        ground = float(world.terrain.height_ft(wp.north_ft, wp.east_ft))
        agl, radial = float(x[U] - ground), float(np.hypot(x[N] - wp.north_ft, x[E] - wp.east_ft))
        g = world.mission.params.guidance
        approach = lp.fast_approach_height_ft if world.mission.landing == LandingMode.FAST \
            else lp.approach_height_ft
        new = st
        if st == "approach" and radial <= g.hover_margin_h_ft and abs(agl - approach) <= \
                g.hover_margin_z_ft and at_rest(x, g.rest_speed_fps):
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

    def hold_point(self, xp: NDArray, rest_speed_fps: float) -> NDArray | None:
        """In ``hold``: the point held, fixed at the first predicted state at rest
        (until then None: the vehicle brakes where it is)."""
        if self.p.phase == "hold" and self.p.hold_ft is None and at_rest(xp, rest_speed_fps):
            self.p.hold_ft = np.array(xp[POS], float)
        return self.p.hold_ft

    def next_waypoint(self, world: World) -> Waypoint | None:
        wps = world.mission.waypoints
        return wps[self.p.index + 1] if self.p.index + 1 < len(wps) else None


def at_rest(x: NDArray, speed_fps: float) -> bool:
    return float(np.linalg.norm(x[VNE])) <= speed_fps and abs(float(x[VU])) <= speed_fps

