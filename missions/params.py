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
from pydantic import Field, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass

from .bounds import CONFIG as _CONFIG
from .bounds import Fps, Fps0, Fps2, Ft, Lag, PosFt, Spacing
from .errors import InputError
from .geodesy import FT_PER_M
from .guidance_params import ContourParams, GuidanceParams, LocalGoalParams
from .names import Limits, Solver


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
