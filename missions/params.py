"""Planner parameters: frozen, validated, every value with its unit in its name.

A parameter set is a tree of frozen dataclasses (pydantic dataclasses: real
``dataclasses`` that validate on construction, forbid unknown keys and NaN).
The built-in set ``renegade`` holds the thesis's values; a mission overrides
any of them under ``planner:`` and ``ctgplan`` reports an unknown or invalid
key with its full path (``planner.ctg.urban.spacing_ft``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from types import MappingProxyType
from typing import Annotated, Any

import yaml
from pydantic import BeforeValidator, ConfigDict, Field, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass

from .errors import InputError
from .geodesy import FT_PER_M
from .names import Limits, LocalGoalRule, Planner, SightCorridor, SightTurn, Solver

_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False, strict=False)

# bounded quantities (docs/guide/mission-files.md, "Bounds and limits"): values outside them have no physical sense here
# and would hang (a 1e-9 s step never advances) or overflow (1e308 ft)
Ft = Annotated[float, Field(ge=0, le=1_000_000.0)]            # a distance, ft
PosFt = Annotated[float, Field(gt=0, le=1_000_000.0)]
Spacing = Annotated[float, Field(ge=1.0, le=10_000.0)]        # a grid or sample spacing, ft
Fps = Annotated[float, Field(gt=0, le=2_000.0)]               # a speed, ft/s
Fps0 = Annotated[float, Field(ge=0, le=2_000.0)]
Fps2 = Annotated[float, Field(gt=0, le=1_000.0)]              # an acceleration, ft/s^2
Lag = Annotated[float, Field(ge=0.01, le=100.0)]              # a time constant, s
Weight = Annotated[float, Field(ge=0, le=1e6)]


@dataclass(frozen=True, config=_CONFIG)
class CtgProfile:
    """How a window of operation is decomposed (thesis §2.2, §4.3.2).

    spacing_ft: node spacing in open space (the coarse cells), ft.
    refine: near obstacles the spacing is ``spacing_ft / refine`` (1 = uniform).
    n_layers: number of horizontal layers of nodes.
    margin_ft: horizontal margin of the window around its two end points, ft.
    vertical_margin_ft: layers span the end points' altitudes +/- this, ft.
    """

    spacing_ft: Spacing = 50.0
    refine: Annotated[int, Field(ge=1, le=8)] = 2
    n_layers: Annotated[int, Field(ge=1, le=200)] = 8
    margin_ft: Ft = 500.0
    vertical_margin_ft: Ft = 100.0


@dataclass(frozen=True, config=_CONFIG)
class CtgParams:
    """The cost-to-go map (thesis §2.3).

    fast_speed_fps: reference speed of nodes in open space, ft/s.
    slow_speed_fps: reference speed of nodes near obstacles, ft/s.
    climb_speed_fps: vertical reference speed, ft/s; an arc takes
        max(horizontal / node speed, vertical / climb speed) seconds.
    near_obstacle_ft: a node within this horizontal distance of an obstacle
        (one that reaches its altitude) is "near": fine spacing, slow speed.
    near_above_ft: a node above an obstacle's top by less than this is near it
        too (flying just over a roof is slow; well above it, not).
    clearance_ft: nodes closer than this to a building or no-fly zone are
        dropped (raised to half the longest arc so that no arc cuts a corner).
    terrain_clearance_ft: nodes less than this above the ground are dropped.
    max_window_area_ft2: largest allowed window (thesis: checked before use).
    max_nodes: largest allowed number of lattice points in a window.
    urban, terrain: decomposition of windows toward urban (types 1, 6) and
        terrain (types 2, 7) waypoints; terrain windows are typically smaller,
        finer and have more layers.
    """

    fast_speed_fps: Fps = 100.0
    slow_speed_fps: Fps = 40.0
    climb_speed_fps: Fps = 10.0
    near_obstacle_ft: Ft = 100.0
    near_above_ft: Ft = 20.0
    clearance_ft: Ft = 20.0
    terrain_clearance_ft: Ft = 30.0
    max_window_area_ft2: Annotated[float, Field(gt=0, le=1e12)] = 4.0e8
    max_nodes: Annotated[int, Field(gt=0, le=1_000_000_000)] = 20_000_000
    urban: CtgProfile = CtgProfile()
    terrain: CtgProfile = CtgProfile(spacing_ft=50.0, refine=2, n_layers=12,
                                     margin_ft=300.0, vertical_margin_ft=300.0)

    def profile(self, environment: str) -> CtgProfile:
        """The decomposition for a waypoint environment ('urban' or 'terrain')."""
        return self.terrain if environment == "terrain" else self.urban


M_TO_FT = FT_PER_M


@dataclass(frozen=True, config=_CONFIG)
class VehicleParams:
    """The vehicle model of thesis §2.5 and its limits (defaults: §2.5 in feet).

    tau_h_s, tau_z_s: first-order lags of the horizontal and vertical
        acceleration commands, s (the cruise mode may have its own).
    tau_h_cruise_s, tau_z_cruise_s: the cruise mode's own lags, s (unset: the
        hover mode's).
    vlim_fps: horizontal speed separating hover (below) from cruise, ft/s.
    max_speed_h_fps: maximum horizontal speed, ft/s.
    min_speed_z_fps, max_speed_z_fps: vertical speed range (up positive), ft/s.
    max_accel_h_hover_fps2, max_accel_h_cruise_fps2: horizontal acceleration
        limit in hover and in cruise, ft/s^2.
    min_accel_z_fps2, max_accel_z_fps2: vertical acceleration range, ft/s^2.
    speed_table_ft, speed_table_fps: the §2.4.1 table: the speed limit for a
        local waypoint at distance d is interpolated at d (ft -> ft/s).
    ceiling_ft: highest altitude the vehicle may be sent to, ft MSL (a waypoint
        above it is an error of ``ctgplan validate``).
    """

    tau_h_s: Lag = 1.0
    tau_z_s: Lag = 1.0
    tau_h_cruise_s: Lag | None = None
    tau_z_cruise_s: Lag | None = None
    vlim_fps: Fps = 5.0 * M_TO_FT
    max_speed_h_fps: Fps = 40.0 * M_TO_FT
    min_speed_z_fps: Annotated[float, Field(ge=-2_000.0, le=2_000.0)] = -3.0 * M_TO_FT
    max_speed_z_fps: Fps = 3.0 * M_TO_FT
    max_accel_h_hover_fps2: Fps2 = 2.0 * M_TO_FT
    max_accel_h_cruise_fps2: Fps2 = 2.0 * M_TO_FT
    min_accel_z_fps2: Annotated[float, Field(ge=-1_000.0, le=1_000.0)] = -2.0 * M_TO_FT
    max_accel_z_fps2: Fps2 = 2.0 * M_TO_FT
    speed_table_ft: tuple[Ft, ...] = (0.0, 50.0, 150.0, 300.0, 600.0)
    speed_table_fps: tuple[Fps, ...] = (10.0, 20.0, 45.0, 80.0, 131.0)
    ceiling_ft: Annotated[float, Field(gt=0, le=100_000.0)] = 15_000.0

    def __post_init__(self) -> None:
        d, v = self.speed_table_ft, self.speed_table_fps
        if len(d) != len(v) or len(d) == 0:
            raise ValueError("speed_table_ft and speed_table_fps need the same, non-zero length")
        if any(b <= a for a, b in zip(d, d[1:])) or any(x <= 0 for x in v):
            raise ValueError("speed_table_ft must increase and speed_table_fps be positive")
        if self.min_speed_z_fps >= self.max_speed_z_fps or self.min_accel_z_fps2 >= self.max_accel_z_fps2:
            raise ValueError("vertical minimum must be below the maximum")


@dataclass(frozen=True, config=_CONFIG)
class MilpParams:
    """The receding-horizon MILP (thesis §2.4.2).

    horizon_steps: H, planning steps of ``step_s`` seconds.
    step_s: the planning period and the plans' time step dt, s (thesis: 1 s).
    polygon_sides: C, sides of the polygons standing for norms.
    big_m: K of the thesis (used as written; the fast build derives its own).
    solver: scip (default), highs, cbc or cp-sat.
    time_limit_s: wall-clock limit of one solve, s (a safety net).
    node_limit: branch-and-bound node limit of one solve: a deterministic work
        limit, so that a result never depends on the machine's speed.
    search_solves: the most MILP solves of one step's search over arrival steps
        (distinct hover and cruise limits), each within ``node_limit``: a
        deterministic work budget for the whole search; past it the step flies the
        cheapest plan found so far, priced in the full model; 0: no budget but the
        wall clock.
    relative_gap, absolute_gap: optimality gaps handed to the solver.
    threads: solver threads (1 for reproducible results).
    warm_start: hint each solve with the previous plan, shifted and re-simulated.
    limits: ``physical`` (default): accelerations hard from the first planned
        step on, horizontal polygons inside the limit circles, speed bounds soft
        but never below what braking at the limits can reach; ``thesis``: every
        limit soft (eqs. 2.10-2.19 as written: a plan may exceed a limit when
        the penalty pays, and the truth envelope then cuts what it cannot fly).
    disturbance_gain: offset-free tracking (beyond the thesis): each step the
        estimate of a constant horizontal acceleration disturbance (the wind's
        push) moves by this share of what the one-step velocity prediction
        error says it misses, and the plan's dynamics carry it (v' = a + d), so
        a hover in steady wind holds its waypoint; 0: the thesis's model, which
        hovers downwind of it.
    """

    horizon_steps: Annotated[int, Field(ge=2, le=60)] = 15
    step_s: Annotated[float, Field(ge=0.05, le=10.0)] = 1.0
    polygon_sides: Annotated[int, Field(ge=4, le=64)] = 16
    big_m: Annotated[float, Field(gt=0, le=1e9)] = 10_000.0
    solver: Solver = Solver.SCIP
    time_limit_s: Annotated[float, Field(gt=0, le=3_600.0)] = 10.0
    node_limit: Annotated[int, Field(gt=0, le=1_000_000_000)] = 100_000
    search_solves: Annotated[int, Field(ge=0, le=100_000)] = 0
    relative_gap: Annotated[float, Field(ge=0, le=1.0)] = 0.0
    absolute_gap: Annotated[float, Field(ge=0, le=1e6)] = 1e-6
    threads: Annotated[int, Field(ge=1, le=64)] = 1
    warm_start: bool = True
    limits: Limits = Limits.PHYSICAL
    disturbance_gain: Annotated[float, Field(ge=0, le=1.0)] = 0.5


@dataclass(frozen=True, config=_CONFIG)
class TakeoffParams:
    """Take-off (thesis §4.3.1): climb rate and target height AGL of each mode.

    normal_climb_fps, normal_height_ft: the normal take-off's climb rate, ft/s, and
        the height AGL it climbs to before the first leg, ft.
    fast_climb_fps, fast_height_ft: the same for the fast take-off (the first leg's
        CTG map computed while it climbs).
    """

    normal_climb_fps: Fps = 2.0
    normal_height_ft: PosFt = 100.0
    fast_climb_fps: Fps = 3.0
    fast_height_ft: PosFt = 50.0


@dataclass(frozen=True, config=_CONFIG)
class LandingParams:
    """Landing (thesis §4.3.1-§4.3.2), normal and fast values.

    approach_height_ft: height AGL above the waypoint where the descent starts.
    descent_fps: descent rate down to ``final_height_ft``.
    recentre_top_ft, recentre_radius_ft: between recentre_top_ft and
        final_height_ft the vehicle must stay within the radius, or climb back.
    climb_back_fps, climb_back_height_ft: the climb back and its height AGL.
    final_height_ft, final_descent_fps: the last, slow part of the descent.
    fast_approach_height_ft, fast_descent_fps, fast_climb_back_fps: the fast
        landing's approach height, descent rate and climb back.
    """

    approach_height_ft: PosFt = 200.0
    descent_fps: Fps = 2.0
    recentre_top_ft: PosFt = 50.0
    recentre_radius_ft: PosFt = 20.0
    climb_back_fps: Fps = 2.0
    climb_back_height_ft: PosFt = 60.0
    final_height_ft: PosFt = 15.0
    final_descent_fps: Fps = 1.0
    fast_approach_height_ft: PosFt = 100.0
    fast_descent_fps: Fps = 3.0
    fast_climb_back_fps: Fps = 3.0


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


@dataclass(frozen=True, config=_CONFIG)
class SimulationParams:
    """The closed-loop simulation: truth dynamics and disturbances (all seeded).

    substep_s: truth integration step, s (the planner runs every milp.step_s).
    wind_speed_fps, wind_from_deg: steady wind, ft/s, blowing from this bearing
        (degrees clockwise from north).
    gust_fps: standard deviation of the gusts (first-order Gauss-Markov per
        horizontal axis), ft/s.
    gust_tau_s: the gusts' correlation time, s.
    drag_per_s: the wind pushes the vehicle with drag_per_s * wind ft/s^2.
    truth_tau_h_s, truth_tau_z_s: the truth's command lags when they differ
        from the planner's (model mismatch); None = the planner's values.
    envelope: the truth saturates what it is commanded at the airframe's
        limits (horizontal and vertical acceleration, vertical speed), so the
        simulation never flies what the helicopter cannot; false gives the
        unlimited lagged model of earlier versions (a drill, not a flight).
    max_accel_h_fps2, min_accel_z_fps2, max_accel_z_fps2, min_speed_z_fps, max_speed_z_fps: the
        envelope's limits; None = the vehicle's (``planner.vehicle``; horizontally
        the hover or cruise value by mode).
    max_sim_s: simulated-time limit of a mission, s (then: timed out).
    trapped_after_s: a leg that gets no nearer its waypoint (3-D, by at least
        ``trapped_min_gain_ft``) for this long, while farther than
        ``trapped_min_distance_ft`` from it, ends the run as ``trapped`` (a
        planner stuck in a pocket, not left to the time limit); 0 = never.
    trapped_min_gain_ft: the least 3-D gain toward the waypoint that counts as
        getting nearer, ft.
    trapped_min_distance_ft: nearer than this to its waypoint a leg is never
        trapped, ft.
    fail_solves_at_s: fault injection for drills and tests: the solves of
        these planning times report a solver failure.
    clearance_tolerance_ft: a flight whose truth comes closer than the
        required clearance (``ctg.clearance_ft`` from buildings and zones,
        ``ctg.terrain_clearance_ft`` above the ground) by more than this, ft,
        is DEGRADED (exit 7); shallower breaches are counted in the summary.
    """

    substep_s: Annotated[float, Field(ge=0.001, le=10.0)] = 0.1
    wind_speed_fps: Fps0 = 0.0
    wind_from_deg: Annotated[float, Field(ge=-360.0, le=720.0)] = 0.0
    gust_fps: Fps0 = 0.0
    gust_tau_s: Lag = 5.0
    drag_per_s: Annotated[float, Field(ge=0, le=100.0)] = 0.1
    truth_tau_h_s: Lag | None = None
    truth_tau_z_s: Lag | None = None
    envelope: bool = True
    max_accel_h_fps2: Fps2 | None = None
    min_accel_z_fps2: Annotated[float, Field(ge=-1_000.0, le=1_000.0)] | None = None
    max_accel_z_fps2: Fps2 | None = None
    min_speed_z_fps: Annotated[float, Field(ge=-2_000.0, le=2_000.0)] | None = None
    max_speed_z_fps: Fps | None = None
    max_sim_s: Annotated[float, Field(gt=0, le=604_800.0)] = 3600.0
    trapped_after_s: Annotated[float, Field(ge=0, le=604_800.0)] = 90.0
    trapped_min_gain_ft: PosFt = 25.0
    trapped_min_distance_ft: PosFt = 200.0
    fail_solves_at_s: tuple[Annotated[float, Field(ge=0, le=604_800.0)], ...] = ()
    clearance_tolerance_ft: Annotated[float, Field(ge=0, le=10_000.0)] = 2.0


@dataclass(frozen=True, config=_CONFIG)
class Params:
    """Every tunable of the planner, grouped by subsystem."""

    ctg: CtgParams = CtgParams()
    vehicle: VehicleParams = VehicleParams()
    milp: MilpParams = MilpParams()
    takeoff: TakeoffParams = TakeoffParams()
    landing: LandingParams = LandingParams()
    guidance: GuidanceParams = GuidanceParams()
    local_goal: LocalGoalParams = LocalGoalParams()
    contour: ContourParams = ContourParams()
    simulation: SimulationParams = SimulationParams()

    def __post_init__(self) -> None:
        if self.simulation.substep_s > self.milp.step_s:
            raise ValueError(f"simulation.substep_s ({self.simulation.substep_s:g} s) must not "
                             f"exceed milp.step_s ({self.milp.step_s:g} s)")


PARAMETER_SETS: Mapping[str, Params] = MappingProxyType({"renegade": Params()})

_ADAPTER = TypeAdapter(Params)


def params_to_dict(params: Params) -> dict[str, Any]:
    return dataclasses.asdict(params)


def deep_merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` applied key by key, recursing into mappings."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


# keys that moved out of ``guidance`` into sections of their own: a file that still uses
# one is told where it went
MOVED = {"guidance": {
    **{f"contour_{k}": f"contour.{k}" for k in (f.name for f in dataclasses.fields(ContourParams))},
    "local_goal": "local_goal.rule", "sight_brake_accel_fps2": "local_goal.brake_accel_fps2",
    "sight_max_error": "local_goal.max_error", "sight_straight_tolerance_ft": "local_goal.straight_tolerance_ft",
    "sight_corridor": "local_goal.corridor", "sight_turn": "local_goal.turn"}}


def apply_overrides(base: Params, overrides: Mapping[str, Any]
                    ) -> tuple[Params | None, list[tuple[tuple[str | int, ...], str, Any]]]:
    """Validate ``base`` + ``overrides``.

    Returns the new parameters (None when invalid) and a list of
    ``(location, message, value)`` for every problem found.
    """
    moved: list[tuple[tuple[str | int, ...], str, Any]] = [
        ((section, key), f"moved: it is now {new}", overrides[section][key])
             for section, keys in MOVED.items() if isinstance(overrides.get(section), Mapping)
             for key, new in keys.items() if key in overrides[section]]
    if moved:
        return None, moved
    merged = deep_merge(params_to_dict(base), overrides)
    try:
        return _ADAPTER.validate_python(merged), []
    except ValidationError as exc:
        return None, [(tuple(e["loc"]), e["msg"], e.get("input")) for e in exc.errors()]


def assignments(items: Iterable[str]) -> dict[str, Any]:
    """``--set`` overrides as the nested mapping ``apply_overrides`` takes:
    ``milp.horizon_steps=10`` -> ``{"milp": {"horizon_steps": 10}}`` (values are YAML;
    a leading ``planner.`` is optional)."""
    over: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. milp.horizon_steps=10")
        node = over
        parts = key.strip().removeprefix("planner.").split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise InputError(f"--set {item!r}: {part} is set to a value and to fields at once")
        node[parts[-1]] = yaml.safe_load(value)
    return over
