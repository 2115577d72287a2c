"""Checks before flight (``ctgplan validate``): every problem of a mission at once.

Each :class:`Finding` names the waypoint or the leg and the field. Errors:
a waypoint (or the start) inside a building or no-fly zone, a waypoint nearer
one than ``planner.ctg.clearance_ft``, below the ground,
outside the terrain's coverage or on a void; a straight leg (types 0 and 3,
which ignore obstacles) that crosses an obstacle or the terrain; a goal that no
CTG node can reach, or whose window is larger than allowed; a take-off from
the air or a flight that starts on the ground without one; an altitude above
the vehicle's ceiling. Warnings: a waypoint lower over the ground than
``planner.ctg.terrain_clearance_ft``; legs
whose clearance to obstacles and terrain falls under a threshold (not within a
buffer of the take-off and landing points, where the ground is meant to be
close); legs whose ground comes from heights below sea level (flown as the sea
surface, or as ground when ``sea_level_floor`` is off). Nothing here reads
files or prints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..missions.errors import CtgplanError
from ..missions.model import OUTSIDE_AREA, LandingMode, TakeoffMode, Waypoint
from ..missions.names import LocalGoalRule, SightCorridor, SightTurn
from ..terrain.dem import DemTerrain
from ..terrain.world import World
from .ctg_cache import CtgCache
from .monitor import clearances

ON_GROUND_FT = 5.0


@dataclass(frozen=True)
class Finding:
    severity: str          # error | warning
    where: str             # "waypoints[2] (W3)", "leg W2 -> W3", "start", "takeoff"
    field: str
    message: str


@dataclass(frozen=True)
class ValidateOptions:
    warn_clearance_ft: float = 50.0      # legs closer than this to an obstacle: a warning
    warn_terrain_ft: float = 50.0        # legs lower than this above the ground: a warning
    ground_buffer_ft: float = 300.0      # around take-off and landing points: no terrain warning
    sample_ft: float = 25.0
    check_ctg: bool = True


def _label(k: int, w: Waypoint) -> str:
    return f"waypoints[{k}] ({w.name})"


def _point_findings(world: World, where: str, item) -> tuple[list[Finding], np.ndarray | None]:
    try:
        p = world.position_ft(item)
        ground = float(world.terrain.height_ft(item.north_ft, item.east_ft))
    except CtgplanError as exc:
        return [Finding("error", where, "position", f"outside the terrain's coverage or on a void ({exc})")], None
    out = []
    c = clearances(world.env, p[None])
    if c.building_ft[0] <= 0:
        out.append(Finding("error", where, "position", f"inside building {c.building[0]}"))
    if c.zone_ft[0] <= 0:
        out.append(Finding("error", where, "position", OUTSIDE_AREA if c.zone[0] == OUTSIDE_AREA
                           else f"inside no-fly zone {c.zone[0]}"))
    ceiling = world.mission.params.vehicle.ceiling_ft
    if p[2] > ceiling:
        out.append(Finding("error", where, "alt_ft", f"{p[2]:.0f} ft MSL is above the vehicle's "
                           f"ceiling ({ceiling:.0f} ft, planner.vehicle.ceiling_ft)"))
    if p[2] < ground - 1e-6:
        out.append(Finding("error", where, "alt_ft", f"{p[2] - ground:.0f} ft below the ground "
                           f"({ground:.0f} ft MSL)"))
    return out, p


def _clearance_findings(world: World, where: str, p: np.ndarray, landing: bool) -> list[Finding]:
    """A waypoint nearer an obstacle than ``planner.ctg.clearance_ft`` (an error: no
    plan can reach it keeping the clearance), or lower over the ground than
    ``terrain_clearance_ft`` (a warning: the leg is held to the waypoint's own height
    above the ground instead; not the landing waypoint)."""
    ctg = world.mission.params.ctg
    c = clearances(world.env, p[None])
    out = []
    for kind, dist, name in (("building", c.building_ft[0], c.building[0]),
                             ("no-fly zone", c.zone_ft[0], c.zone[0])):
        if 0 < dist < ctg.clearance_ft - 1e-6:
            out.append(Finding("error", where, "position", f"{dist:.1f} ft from {kind} {name}, "
                               f"nearer than planner.ctg.clearance_ft ({ctg.clearance_ft:g} ft)"))
    agl = float(c.terrain_ft[0])
    if not landing and np.isfinite(agl) and agl < ctg.terrain_clearance_ft - 1e-6:
        out.append(Finding("warning", where, "alt_ft", f"{agl:.0f} ft above the ground, lower than "
                           f"planner.ctg.terrain_clearance_ft ({ctg.terrain_clearance_ft:g} ft): "
                           "the leg is held to this height above the ground instead"))
    return out


def _leg_samples(a: np.ndarray, b: np.ndarray, step_ft: float) -> np.ndarray:
    n = max(int(np.ceil(np.linalg.norm(b - a) / step_ft)), 1) + 1
    return a + np.outer(np.linspace(0.0, 1.0, n), b - a)


def _leg_findings(world: World, name: str, a: np.ndarray, b: np.ndarray, straight: bool,
                  near_ground: np.ndarray, o: ValidateOptions) -> list[Finding]:
    pts = _leg_samples(a, b, o.sample_ft)
    c = clearances(world.env, pts)
    out = []
    if straight:
        for kind, arr, names in (("building", c.building_ft, c.building), ("no-fly zone", c.zone_ft, c.zone)):
            hit = np.flatnonzero(arr <= 0)
            if len(hit):
                out.append(Finding("error", name, "type", f"a straight leg (types 0 and 3 ignore "
                                   f"obstacles) crosses {kind} {names[hit[0]]}"))
        if not np.isfinite(c.terrain_ft).all():
            out.append(Finding("error", name, "position", "the leg leaves the terrain's coverage"))
        low = np.flatnonzero(np.isfinite(c.terrain_ft) & (c.terrain_ft < 0))
        if len(low):
            out.append(Finding("error", name, "type", f"a straight leg crosses the terrain "
                               f"({-c.terrain_ft[low].max():.0f} ft below it at worst)"))
    if not out:
        closest = float(np.min(np.minimum(c.building_ft, c.zone_ft)))
        if closest < o.warn_clearance_ft:
            out.append(Finding("warning", name, "position", f"the straight way passes {closest:.0f} ft "
                               f"from an obstacle (threshold {o.warn_clearance_ft:g} ft)"))
        far = np.min(np.linalg.norm(pts[:, None, :2] - near_ground[None, :, :2], axis=2), axis=1) \
            > o.ground_buffer_ft if len(near_ground) else np.ones(len(pts), bool)
        terr = c.terrain_ft[far]
        if len(terr) and np.isfinite(terr).all() and terr.min() < o.warn_terrain_ft:
            out.append(Finding("warning", name, "alt_ft", f"the straight way passes {terr.min():.0f} ft "
                               f"above the ground (threshold {o.warn_terrain_ft:g} ft)"))
    return out


def _water_findings(world: World, name: str, a: np.ndarray, b: np.ndarray,
                    o: ValidateOptions) -> list[Finding]:
    """A warning when the ground under the straight way comes from heights below 0 ft MSL."""
    terrain = world.terrain
    if not isinstance(terrain, DemTerrain) or not terrain.has_sea:
        return []
    pts = _leg_samples(a, b, o.sample_ft)
    below = terrain.below_sea_level(pts[:, 0], pts[:, 1])
    if not below.any():
        return []
    deepest = float(np.nanmin(terrain.dem_height_ft(pts[below, 0], pts[below, 1], strict=False)))
    share = f"{below.mean():.0%} of the way, down to {deepest:.0f} ft MSL"
    if terrain.sea_level_floor:
        return [Finding("warning", name, "terrain", f"the ground under this leg comes from heights "
                        f"below sea level ({share}): flown as the sea surface at 0 ft MSL "
                        "(terrain.sea_level_floor: false if it is land)")]
    return [Finding("warning", name, "terrain", f"the ground under this leg is below sea level "
                    f"({share}) and flown as ground: terrain.sea_level_floor is off")]


def _phase_findings(world: World, start_agl_ft: float) -> list[Finding]:
    m = world.mission
    out = []
    if m.takeoff != TakeoffMode.NONE and start_agl_ft > ON_GROUND_FT:
        out.append(Finding("error", "takeoff", "takeoff", f"a take-off, but the start is "
                           f"{start_agl_ft:.0f} ft above the ground"))
    if m.takeoff == TakeoffMode.NONE and start_agl_ft <= ON_GROUND_FT:
        out.append(Finding("error", "start", "alt_ft", "the start is on the ground and there is "
                           "no take-off (takeoff: normal or fast)"))
    if m.landing != LandingMode.NONE and m.takeoff == TakeoffMode.NONE:
        out.append(Finding("warning", "landing", "landing", "a landing without a take-off"))
    return out


def _parameter_findings(world: World) -> list[Finding]:
    """Parameters that cannot take effect as set."""
    lg = world.mission.params.local_goal
    # (with rule: disc the sight rule, and with it the turn, is off as a whole)
    if (lg.turn == SightTurn.THROUGH and lg.rule != LocalGoalRule.DISC
            and lg.corridor != SightCorridor.REGION):
        return [Finding("warning", "planner.local_goal", "turn", "turn: through (the "
                        "default) takes effect only with corridor: region (here "
                        f"{lg.corridor}): corners are flown as turn: stop")]
    return []


def validate(world: World, o: ValidateOptions = ValidateOptions(),
             cache: CtgCache | None = None) -> list[Finding]:
    """Every finding of ``world.mission``, errors first, in mission order.

    The CTG maps the checks build go into ``cache`` when one is given, so that a
    flight started from it does not build them again.
    """
    m, cache = world.mission, CtgCache() if cache is None else cache
    found, start = _point_findings(world, "start", m.start)
    found += [Finding("warning", "obstacle_files", "height", note) for note in m.notes]
    found += _parameter_findings(world)
    positions = [start]
    for k, w in enumerate(m.waypoints):
        f, p = _point_findings(world, _label(k, w), w)
        found += f
        landing = k == len(m.waypoints) - 1 and m.landing != LandingMode.NONE
        found += _clearance_findings(world, _label(k, w), p, landing) if p is not None and not f else []
        positions.append(p)
    if start is not None:
        agl = float(start[2] - world.terrain.height_ft(m.start.north_ft, m.start.east_ft))
        found += _phase_findings(world, agl)
    ground_pts = [p for p, flag in ((start, m.takeoff != TakeoffMode.NONE),
                                    (positions[-1], m.landing != LandingMode.NONE))
                  if flag and p is not None]
    near_ground = np.array(ground_pts) if ground_pts else np.zeros((0, 3))
    for k, w in enumerate(m.waypoints):
        a, b = positions[k], positions[k + 1]
        prev = "start" if k == 0 else m.waypoints[k - 1].name
        if a is None or b is None:
            continue
        leg = f"leg {prev} -> {w.name}"
        straight = w.type.environment == "simple"
        found += _leg_findings(world, leg, a, b, straight, near_ground, o) if straight else []
        found += _water_findings(world, leg, a, b, o)
        if w.type.uses_ctg and o.check_ctg and not any(
                f.severity == "error" and f.where == _label(k, w) for f in found):
            try:
                ctg = cache.get(world, w.name, None, "checked before flight")
                if not np.isfinite(ctg.cost_at(a[None])[0]):
                    found.append(Finding("error", _label(k, w), "position", f"no CTG route from "
                                         f"{prev} to {w.name}: the goal is cut off by obstacles"))
            except CtgplanError as exc:
                found.append(Finding("error", _label(k, w), "position", f"no CTG route: {exc}"))
    return sorted(found, key=lambda f: f.severity != "error")
