"""Clearance kept, from the truth samples: the least 3-D clearance per obstacle class,
the time spent below the required clearance, and each breach as an interval.

The required clearances are the planner's own (``planner.ctg``):

- buildings: ``clearance_ft`` from walls and above roofs, in 3-D (the distance
  to the prism, as the monitor measures it);
- no-fly zones: ``clearance_ft`` horizontally (a zone bars its whole column);
- terrain: ``terrain_clearance_ft`` above the ground, or the lowest waypoint's
  height above its ground where a mission asks to fly lower; take-off and
  landing, near the ground by design, are left out.

A breach deeper than ``simulation.clearance_tolerance_ft`` makes a completed
flight DEGRADED (exit 7); shallower ones are counted, not flagged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

CLASSES = (("buildings", "building_ft"), ("no_fly_zones", "zone_ft"), ("terrain", "terrain_ft"))
MAX_INTERVALS = 50           # listed per class (the count and the times are always whole)
SAMPLE_GAP_S = 0.5           # samples further apart than this end an interval


@dataclass(frozen=True)
class Required:
    """The clearance each class must keep, ft, and the depth of a breach that counts."""

    buildings_ft: float
    no_fly_zones_ft: float
    terrain_ft: float
    tolerance_ft: float

    @classmethod
    def from_params(cls, params: dict[str, Any] | None, lowest_waypoint_agl_ft: float | None = None
                    ) -> Required | None:
        """From the resolved parameters as a dict; None when they do not say (an old or
        foreign log)."""
        if not isinstance(params, dict):
            return None
        try:
            c, sim = params["ctg"], params.get("simulation", {})
            clearance = float(c["clearance_ft"])
            terrain = float(c["terrain_clearance_ft"])
            tolerance = float(sim.get("clearance_tolerance_ft", 2.0))
        except (KeyError, TypeError, ValueError, AttributeError):
            return None
        if lowest_waypoint_agl_ft is not None and np.isfinite(lowest_waypoint_agl_ft):
            terrain = min(terrain, max(float(lowest_waypoint_agl_ft), 0.0))
        if not all(np.isfinite(v) and v >= 0 for v in (clearance, terrain, tolerance)):
            return None
        return cls(clearance, clearance, terrain, tolerance)


def breach_intervals(t_s: np.ndarray, depth_ft: np.ndarray, points: np.ndarray
                     ) -> list[dict[str, Any]]:
    """Runs of consecutive samples below the required clearance (``depth_ft`` > 0)."""
    below = depth_ft > 0
    if not below.any():
        return []
    idx = np.flatnonzero(below)
    cut = np.flatnonzero((np.diff(idx) > 1) | (np.diff(t_s[idx]) > SAMPLE_GAP_S)) + 1
    out = []
    for run in np.split(idx, cut):
        k = run[int(np.argmax(depth_ft[run]))]
        out.append({"from_s": float(t_s[run[0]]), "until_s": float(t_s[run[-1]]),
                    "deepest_ft": float(depth_ft[k]), "at_s": float(t_s[k]),
                    "position_ft": [float(v) for v in points[k, :3]]})
    return out


def _sample_dt(t_s: np.ndarray) -> np.ndarray:
    if len(t_s) < 2:
        return np.zeros(len(t_s))
    dt = np.diff(t_s, prepend=t_s[0])
    dt[0] = dt[1] if len(dt) > 1 else 0.0
    return np.clip(dt, 0.0, SAMPLE_GAP_S)


def account(t_s: np.ndarray, x: np.ndarray, clear: dict[str, np.ndarray], near_ground: np.ndarray,
            req: Required) -> dict[str, Any]:
    """Per class: the least clearance, the requirement, the time below it and the breaches
    (deeper than the tolerance: ``deep``), from the truth samples."""
    dt = _sample_dt(t_s)
    out: dict[str, Any] = {"tolerance_ft": req.tolerance_ft}
    deep_total = 0
    for name, key in CLASSES:
        c = np.asarray(clear.get(key, np.full(len(t_s), np.inf)), float)
        sel = ~near_ground if name == "terrain" else np.ones(len(t_s), bool)
        need = float(getattr(req, f"{name}_ft"))
        # off the DEM (terrain -inf) is an incursion of the monitor's, not a depth
        depth = np.where(sel & np.isfinite(c), need - c, -np.inf)
        runs = breach_intervals(t_s, depth, x)
        deep = [r for r in runs if r["deepest_ft"] > req.tolerance_ft]
        deep_total += len(deep)
        finite = c[sel & np.isfinite(c)]
        out[name] = {"required_ft": need,
                     "min_ft": float(finite.min()) if len(finite) else None,
                     "breach_s": float(dt[depth > 0].sum()),
                     "deepest_breach_ft": float(depth.max()) if runs else 0.0,
                     "breaches": len(runs), "deep_breaches": len(deep),
                     "intervals": runs[:MAX_INTERVALS]}
    out["deep_breaches"] = deep_total
    return out


def breach_line(acc: dict[str, Any] | None) -> str:
    """The flight's clearance breaches deeper than the tolerance, in one phrase ('' none)."""
    if not acc or not acc.get("deep_breaches"):
        return ""
    parts = []
    for name, _ in CLASSES:
        c = acc.get(name) or {}
        if c.get("deep_breaches"):
            parts.append(f"{name.replace('_', '-')} {c['deepest_breach_ft']:.1f} ft deep below "
                         f"{c['required_ft']:.0f} ft for {c['breach_s']:.1f} s")
    return "clearance breached: " + ", ".join(parts)


def lowest_waypoint_agl_ft(world: Any) -> float | None:
    """The lowest height above its ground the mission asks to fly at: its waypoints (a
    contour waypoint less its band's lower margin) and a start in the air (no take-off).
    None without waypoints or ground."""
    m = world.mission
    margin = float(m.params.contour.margin_minus_ft)
    heights = []
    if str(m.takeoff) == "none":
        start = world.position_ft(m.start)
        heights.append(float(start[2]) - float(world.terrain.height_ft(start[0], start[1])))
    for wp in m.waypoints:
        ground = float(world.terrain.height_ft(wp.north_ft, wp.east_ft))
        h = float(world.position_ft(wp)[2]) - ground
        heights.append(h - margin if wp.type.environment == "contour" else h)
    finite = [h for h in heights if np.isfinite(h)]
    return min(finite) if finite else None


def breaches(summary: dict[str, Any] | None) -> list[dict[str, Any]]:
    """The breaches deeper than the tolerance a summary lists, each with its class and
    required clearance (for the report's marks)."""
    acc = (summary or {}).get("clearance") or {}
    tol = float(acc.get("tolerance_ft", 0.0) or 0.0)
    out = []
    for name, _ in CLASSES:
        c = acc.get(name) or {}
        for r in c.get("intervals") or []:
            if isinstance(r, dict) and float(r.get("deepest_ft", 0.0)) > tol:
                out.append({**r, "class": name, "required_ft": c.get("required_ft")})
    return out
