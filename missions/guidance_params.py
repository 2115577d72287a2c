"""The guidance parameters: the mission sequencer, the local waypoint of CTG legs and the
contour legs (``planner.guidance``, ``planner.local_goal``, ``planner.contour``)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field
from pydantic.dataclasses import dataclass

from .bounds import CONFIG as _CONFIG
from .bounds import Fps, Fps2, Ft, PosFt, Spacing, Weight
from .names import LocalGoalRule, Planner, SightCorridor, SightTurn


def _corridor_kind(value: Any) -> Any:
    """``local_goal.corridor``'s booleans (its first form): true is ``line``."""
    return {True: "line", False: "off"}.get(value, value) if isinstance(value, bool) else value


@dataclass(frozen=True, config=_CONFIG)
class GuidanceParams:
    """The mission sequencer (thesis §4.3.2): arrivals, maps ahead, failures, the planner.

    hover_margin_h_ft, hover_margin_z_ft: arrival margins of hover waypoints
        (types 0, 1, 2, 4), ft; a hover waypoint is reached inside them at rest.
    rest_speed_fps: "at rest": horizontal and vertical speed below this, ft/s.
    brake_accel_fps2: toward a hover waypoint the speed bound is at most
        sqrt(2 * brake_accel_fps2 * distance left), ft/s^2 (not on a contour leg
        nor with ``local_goal.rule: sight``: those brake at ``local_goal.brake_accel_fps2``).
    transition_margin_h_ft, transition_margin_z_ft: the larger arrival margins
        of transition waypoints (types 3, 5, 6, 7), ft.
    next_map_distance_ft: the next waypoint's CTG map is computed when the
        vehicle is this close to the current goal (thesis: 300 ft).
    map_lead_s: a vehicle predicted to reach its map's window edge within this
        time gets a larger map, computed off the step's critical path and used
        from this time on, s (0: only once it has left the window).
    airspeed_gust_margin: in wind the speed bound keeps the airspeed within the
        limit less this times the recent peak of the wind the estimate missed
        (its one-step velocity error over the drag, decaying by a fifth a step):
        the gusts it has not caught up with; 0: the estimate taken as exact.
    max_consecutive_failures: abort after this many failed solves in a row.
    planner: what flies the urban legs (types 1, 6): ``ctg`` (the thesis: the local
        waypoint on the global cost-to-go map), or the alternatives the thesis
        rejects (§1.1.2-1.1.3), to compare on the same closed loop:
        ``obstacle-milp`` (no map: per step the MILP of eqs. 1.41-1.47 with the
        obstacles within the horizon's reach as faces with binaries, aimed at
        the waypoint itself) or ``visibility`` (the local waypoint on the
        shortest path of a visibility graph through the corners of the grown
        footprints). Terrain legs (types 2, 7) keep the CTG map.
    hover_input_rate_weight: weight of sum |input[t] - input[t-1]| (ft/s^2, from
        the command flown now) in the objective of hover arrivals (arrive and
        stay: hover waypoints, take-off, landing, holds) within twice their
        margins of the goal; 0 is the thesis's objective. Without it the plan
        re-centres on the waypoint dead-beat, flipping the acceleration across
        the command lag in one step, and a vehicle whose true lag is shorter
        than the model's overshoots into a limit cycle that never comes to rest.
    """

    hover_margin_h_ft: PosFt = 10.0
    hover_margin_z_ft: PosFt = 5.0
    rest_speed_fps: Fps = 1.5
    brake_accel_fps2: Fps2 = 3.0
    transition_margin_h_ft: PosFt = 60.0
    transition_margin_z_ft: PosFt = 20.0
    next_map_distance_ft: Ft = 300.0
    map_lead_s: Annotated[float, Field(ge=0, le=60.0)] = 3.0
    airspeed_gust_margin: Annotated[float, Field(ge=0.0, le=10.0)] = 2.0
    max_consecutive_failures: Annotated[int, Field(ge=1, le=10_000)] = 5
    hover_input_rate_weight: Weight = 1.0
    planner: Planner = Planner.CTG


@dataclass(frozen=True, config=_CONFIG)
class LocalGoalParams:
    """The local waypoint of CTG legs (thesis §2.4.1, and the rule in sight beyond it).

    rule: how CTG legs choose the MILP's goal: ``sight`` (the default, beyond
        the thesis: the farthest point of the route within the horizon's reach
        whose straight way is clear, speed bounded by stopping at
        ``brake_accel_fps2`` after the command lag, the plan kept in the
        free region of ``corridor``), ``disc`` (the thesis, §2.4.1: where
        the CTG route leaves the largest obstacle-free disc around the vehicle,
        speed from the table; 1.2-1.7x slower on the urban examples) or ``auto``:
        ``sight`` while the one-step prediction error (the larger of ft and ft/s,
        a peak decaying by 0.8 per step) stays at most ``max_error``, the
        free disc otherwise (wind, a lag mismatch).
    max_error: the prediction error (ft and ft/s) up to which ``auto`` picks
        ``sight``.
    brake_accel_fps2: the braking of ``sight`` (and of its hover approach) and
        of a contour leg's approach to a hover waypoint (type 4), after the
        command lag, ft/s^2.
    straight_tolerance_ft: ``sight`` stops not at its goal but where the route
        past it leaves the sight line's extension by more than this (0: at the
        goal); a route that only changes height there needs no stop.
    corridor: where ``sight`` keeps the plan (soft, priced as a speed excess):
        ``region`` (default): the convex free polygon around the sight line (a
        half-plane per nearby obstacle, the CTG clearance kept, a floor over the
        roofs within reach; ``planner.free_region``); ``line`` (``true``): the free
        band around the line (its half-width the line's distance to the nearest
        obstacle less the clearance); ``off`` (``false``): nowhere (in wind
        ``sight`` alone hit a building).
    turn: what ``sight`` does where the route turns out of sight past its
        goal, on urban legs: ``through`` (the default) also takes the
        farthest route point in sight of the goal, aims the plan there and keeps
        it in the union of the two lines' free regions (a binary a step), the
        speed bounded by stopping at that point: the plan turns the corner
        itself (``corridor: region`` only; a hover waypoint past the turn
        is approached as with ``stop``); ``stop`` bounds the speed by stopping at
        the goal (or where the route leaves the line's extension).
    """

    rule: LocalGoalRule = LocalGoalRule.SIGHT
    brake_accel_fps2: Fps2 = 6.0
    max_error: Annotated[float, Field(ge=0, le=1_000.0)] = 0.5
    straight_tolerance_ft: Annotated[float, Field(ge=0, le=1_000.0)] = 25.0
    corridor: Annotated[SightCorridor, BeforeValidator(_corridor_kind)] = SightCorridor.REGION
    turn: SightTurn = SightTurn.THROUGH


@dataclass(frozen=True, config=_CONFIG)
class ContourParams:
    """Contour legs (types 4, 5; thesis §3.2): the local goal, the terrain fit, the band.

    lookahead_ft: the contour local goal is at most this far ahead on the line to
        the waypoint (thesis: 600 ft).
    margin_plus_ft, margin_minus_ft: the contour band around the waypoint's
        height AGL above the modelled terrain, ft.
    sample_ft: spacing of the terrain points along the contour line, ft.
    max_segments: alpha_nbrlim of the terrain fit (eq. 3.27).
    cross_gain_per_s: gain of the command that damps the velocity across the
        contour plane (the plane's MILP cannot see it), 1/s.
    slope_lookahead_ft: how far ahead the terrain sets the contour speed bound
        (the climb or descent the vehicle can still fly), ft.
    min_speed_fps: that bound is never below this, ft/s.
    center_weight: weight of the distance from the commanded height inside the
        band in the contour MILP, per ft and step (0: eq. 3.47 as written, which
        rides the band's edge).
    margin_use: the share of the band's margin the speed bound lets a climb or
        descent spend (1: ride to the band's edge; less keeps room for the lag
        and the crests between terrain samples).
    brake_accel_fps2: the braking that bound counts on before a climb or descent
        ahead (0: the speed held all the way to it), ft/s^2. Near the
        acceleration limit it is not safe: at 5 Jacksboro's W4 meets its ridge
        too fast and flies into it.
    """

    lookahead_ft: PosFt = 600.0
    margin_plus_ft: Ft = 25.0
    margin_minus_ft: Ft = 15.0
    sample_ft: Spacing = 50.0
    max_segments: Annotated[int, Field(ge=1, le=20)] = 5
    cross_gain_per_s: Annotated[float, Field(ge=0, le=100.0)] = 0.5
    slope_lookahead_ft: PosFt = 2000.0
    min_speed_fps: Fps = 10.0
    center_weight: Weight = 1.0
    margin_use: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0
    brake_accel_fps2: Annotated[float, Field(ge=0.0, le=1_000.0)] = 3.0
