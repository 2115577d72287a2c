"""Limit accounting: how close the flown truth and the plans come to the vehicle's limits.

A result is only as good as its physics: every flown speed and acceleration is
compared with the limit of the parameter set the run flew (``planner.vehicle``),
per sample, with the exact Euclidean norm for the horizontal quantities (the
MILP's C-sided polygon is drawn inside the circle, so a plan that holds its
polygon limit holds the true one too):

- ``speed_h``: |v_north, v_east| / max_speed_h_fps;
- ``speed_air_h``: the airspeed |v - wind| / max_speed_h_fps, with the truth's wind
  of each sample (a helicopter's speed limit is an airspeed limit; calm: ``speed_h``);
- ``speed_z``: climb / max_speed_z_fps, descent / -min_speed_z_fps;
- ``accel_h``: |a_north, a_east| / max_accel_h (hover or cruise value, by the
  sample's mode: hover at or below vlim_fps);
- ``accel_z``: upward / max_accel_z_fps2, downward / -min_accel_z_fps2.

Accelerations are the airframe's (the state's acceleration components); the
wind's push on the velocity is a disturbance, not something the rotor does.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...planner.truth import SAT_BITS
from ..log import messages

QUANTITIES = ("speed_h", "speed_air_h", "speed_z", "accel_h", "accel_z")


@dataclass(frozen=True)
class Limits:
    """The vehicle limits a run is measured against (``planner.vehicle``)."""

    max_speed_h_fps: float
    min_speed_z_fps: float
    max_speed_z_fps: float
    max_accel_h_hover_fps2: float
    max_accel_h_cruise_fps2: float
    min_accel_z_fps2: float
    max_accel_z_fps2: float
    vlim_fps: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Limits:
        """From the resolved parameters as a dict (``params.json`` of a log)."""
        v = params["vehicle"]
        return cls(*(float(v[k]) for k in (
            "max_speed_h_fps", "min_speed_z_fps", "max_speed_z_fps", "max_accel_h_hover_fps2",
            "max_accel_h_cruise_fps2", "min_accel_z_fps2", "max_accel_z_fps2", "vlim_fps")))


def ratios(x: np.ndarray, lim: Limits, wind: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Flown / limit of each quantity, per row of the (N, 9) states ``x``; ``wind`` (N, 2)
    the air's velocity (north, east) at each row, None: calm."""
    x = np.asarray(x, float).reshape(-1, 9)
    speed_h = np.hypot(x[:, 3], x[:, 4])
    air = x[:, 3:5] if wind is None else x[:, 3:5] - np.asarray(wind, float).reshape(-1, 2)
    a_h_lim = np.where(speed_h <= lim.vlim_fps, lim.max_accel_h_hover_fps2, lim.max_accel_h_cruise_fps2)
    vz, az = x[:, 5], x[:, 8]
    return {
        "speed_h": speed_h / lim.max_speed_h_fps,
        "speed_air_h": np.hypot(air[:, 0], air[:, 1]) / lim.max_speed_h_fps,
        "speed_z": np.where(vz >= 0, vz / lim.max_speed_z_fps, vz / min(lim.min_speed_z_fps, -1e-9)),
        "accel_h": np.hypot(x[:, 6], x[:, 7]) / a_h_lim,
        "accel_z": np.where(az >= 0, az / lim.max_accel_z_fps2, az / min(lim.min_accel_z_fps2, -1e-9)),
    }


def _dt(t: np.ndarray) -> np.ndarray:
    """The time each sample stands for (its spacing to the previous one)."""
    if len(t) == 0:
        return np.zeros(0)
    d = np.diff(t, prepend=t[0])
    if len(t) > 1:
        d[0] = d[1]
    return d


def account(t: np.ndarray, x: np.ndarray, lim: Limits, sel: np.ndarray | None = None,
            wind: np.ndarray | None = None) -> dict[str, dict[str, float | None]]:
    """Per quantity: the worst flown/limit ratio and the seconds spent above the limit."""
    r = ratios(x, lim, wind)
    dt = _dt(np.asarray(t, float))
    sel = np.ones(len(dt), bool) if sel is None else sel
    out: dict[str, dict[str, float | None]] = {}
    for q in QUANTITIES:
        v = r[q][sel]
        out[q] = {"max_ratio": float(v.max()) if len(v) else None,
                  "time_above_s": float(dt[sel][v > 1.0 + 1e-9].sum()) if len(v) else 0.0}
    return out


def worst(acc: Mapping[str, Mapping[str, float | None]]) -> float | None:
    """The largest ratio over the quantities of one :func:`account`."""
    vals = [v["max_ratio"] for v in acc.values() if v["max_ratio"] is not None]
    return float(max(vals)) if vals else None


def plan_ratio(steps: list[Mapping[str, Any]], lim: Limits) -> float | None:
    """The worst ratio over the planned states of every step (step 1 on: step 0 is the
    predicted start, which the plan cannot change)."""
    worst_r = None
    for s in steps:
        ps = messages.rows(s.get("plan", {}))
        if len(ps) < 2:
            continue
        r = ratios(ps[1:], lim)
        m = max(float(v.max()) for v in r.values())
        worst_r = m if worst_r is None else max(worst_r, m)
    return worst_r


def saturation(states_topic: list[Mapping[str, Any]], dt_s: float | None = None) -> dict[str, Any]:
    """How often the truth envelope held the vehicle: samples and seconds per limit."""
    flags = np.concatenate([np.asarray(m.get("saturated") or [], int) for m in states_topic]) \
        if states_topic else np.zeros(0, int)
    if dt_s is None:
        t = np.concatenate([np.asarray(m["t_s"], float) for m in states_topic]) if states_topic \
            else np.zeros(0)
        dt_s = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out: dict[str, Any] = {}
    for name, bit in SAT_BITS.items():
        n = int(np.count_nonzero(flags & bit)) if len(flags) else 0
        out[name] = {"samples": n, "time_s": n * dt_s}
    return out
