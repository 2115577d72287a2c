"""Truth dynamics of the closed loop: the §2.5 model integrated finer, plus wind.

Continuous model per axis: p' = v, v' = a + d, a' = (u - a) / tau, with the
truth's own lags (``truth_tau_*``: model mismatch when they differ from the
planner's). ``d`` is the wind's push on the horizontal axes,
``drag_per_s * wind`` (ft/s^2), with wind = steady + gusts. Gusts are a
first-order Gauss-Markov process per horizontal axis (std ``gust_fps``,
correlation time ``gust_tau_s``), drawn from a seeded generator, so a seed
fixes the whole disturbance history. Each substep is integrated exactly
(zero-order hold on u and d) with the matrix exponential.

The physical envelope (``planner.simulation.envelope``, on by default): after
each substep the airframe's acceleration is held inside its limits (the
horizontal one as a circle, hover or cruise value by mode; the vertical one as
a range) and the vertical speed inside its range (the vertical acceleration
that would push it further is cut). The lagged model alone follows any
command, so without the envelope a plan beyond the limits is flown as if a
helicopter could. Every sample says which limits held it (:data:`SAT_BITS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..missions.params import Params
from .vehicle import AE, AN, ANE, AU, VNE, VU, continuous, discretize

SAT_ACCEL_H, SAT_ACCEL_Z, SAT_SPEED_Z = 1, 2, 4
SAT_BITS = {"accel_h": SAT_ACCEL_H, "accel_z": SAT_ACCEL_Z, "speed_z": SAT_SPEED_Z}


@dataclass(frozen=True)
class Envelope:
    """The airframe's limits the truth holds (ft/s, ft/s^2); None: no envelope."""

    accel_h_hover_fps2: float
    accel_h_cruise_fps2: float
    accel_z_fps2: tuple[float, float]
    speed_z_fps: tuple[float, float]

    @classmethod
    def from_params(cls, p: Params) -> Envelope | None:
        v, s = p.vehicle, p.simulation
        if not s.envelope:
            return None
        def pick(own, veh):
            return (veh if own is None else own)
        return cls(pick(s.max_accel_h_fps2, v.max_accel_h_hover_fps2),
                   pick(s.max_accel_h_fps2, v.max_accel_h_cruise_fps2),
                   (pick(s.min_accel_z_fps2, v.min_accel_z_fps2), pick(s.max_accel_z_fps2, v.max_accel_z_fps2)),
                   (pick(s.min_speed_z_fps, v.min_speed_z_fps), pick(s.max_speed_z_fps, v.max_speed_z_fps)))

    def hold(self, x: NDArray, hover: bool) -> tuple[NDArray, int]:
        """``x`` with its acceleration and vertical speed inside the limits, and which held."""
        flags = 0
        lim_h = self.accel_h_hover_fps2 if hover else self.accel_h_cruise_fps2
        tol = 1e-9
        a_h = float(np.hypot(x[AN], x[AE]))
        if a_h > lim_h * (1 + tol):
            x[ANE] *= lim_h / a_h
            flags |= SAT_ACCEL_H
        lo, hi = self.accel_z_fps2
        if not lo - tol <= x[AU] <= hi + tol:
            x[AU] = min(max(x[AU], lo), hi)
            flags |= SAT_ACCEL_Z
        lo, hi = self.speed_z_fps
        if not lo - tol <= x[VU] <= hi + tol:
            x[VU] = min(max(x[VU], lo), hi)
            # the vertical acceleration that pushes beyond the range is cut
            x[AU] = min(x[AU], 0.0) if x[VU] >= hi else max(x[AU], 0.0)
            flags |= SAT_SPEED_Z
        return x, flags


@dataclass(frozen=True)
class TruthModel:
    phi_hover: NDArray       # (9, 9) over one substep
    gam_hover: NDArray       # (9, 5): columns u (3) then d (2)
    phi_cruise: NDArray
    gam_cruise: NDArray
    substep_s: float
    vlim_fps: float
    envelope: Envelope | None = None

    @classmethod
    def from_params(cls, p: Params) -> TruthModel:
        v, s = p.vehicle, p.simulation
        tau_h = s.truth_tau_h_s or v.tau_h_s
        tau_z = s.truth_tau_z_s or v.tau_z_s
        tau_hc = s.truth_tau_h_s or v.tau_h_cruise_s or v.tau_h_s
        tau_zc = s.truth_tau_z_s or v.tau_z_cruise_s or v.tau_z_s
        hover = _discrete(tau_h, tau_z, s.substep_s)
        cruise = _discrete(tau_hc, tau_zc, s.substep_s)
        return cls(*hover, *cruise, s.substep_s, v.vlim_fps, Envelope.from_params(p))

    def step(self, x: NDArray, u: NDArray, d: NDArray) -> tuple[NDArray, int]:
        """The state one substep on, and the envelope's flags (0: no limit held it)."""
        hover = float(np.hypot(*x[VNE])) <= self.vlim_fps
        phi, gam = (self.phi_hover, self.gam_hover) if hover else (self.phi_cruise, self.gam_cruise)
        nxt = phi @ x + gam @ np.concatenate([u, d])
        if self.envelope is None:
            return nxt, 0
        return self.envelope.hold(nxt, float(np.hypot(*nxt[VNE])) <= self.vlim_fps)


def _discrete(tau_h: float, tau_z: float, dt: float) -> tuple[NDArray, NDArray]:
    a, b = continuous(tau_h, tau_z, 3)
    e = np.zeros((9, 2))
    e[3, 0] = e[4, 1] = 1.0                    # the wind pushes the horizontal velocities
    return discretize(a, np.hstack([b, e]), dt)


class Wind:
    """Steady wind plus seeded gusts; ``push(t)`` is the disturbance acceleration."""

    def __init__(self, p: Params, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.reconfigure(p)
        self.gust = self.gust_fps * self.rng.standard_normal(2) if self.gust_fps > 0 else np.zeros(2)

    def reconfigure(self, p: Params) -> None:
        """New wind parameters (a set_parameters event); the gust keeps its current value."""
        s = p.simulation
        frm = np.radians(s.wind_from_deg)
        # blowing *from* the bearing: the air moves the opposite way
        self.steady_fps = -s.wind_speed_fps * np.array([np.cos(frm), np.sin(frm)])
        self.gust_fps, self.tau_s, self.drag = s.gust_fps, s.gust_tau_s, s.drag_per_s
        self.dt = s.substep_s

    def velocity_fps(self) -> NDArray:
        return self.steady_fps + self.gust

    def advance(self) -> NDArray:
        """The push over the next substep, then the gust process moves one substep on."""
        push = self.drag * self.velocity_fps()
        if self.gust_fps > 0:
            r = np.exp(-self.dt / self.tau_s)
            self.gust = r * self.gust + self.gust_fps * np.sqrt(1 - r * r) * self.rng.standard_normal(2)
        return push


@dataclass(frozen=True)
class Flown:
    """The truth over one planning step: every substep's time, state, wind and envelope flags."""

    t_s: NDArray             # (n,)
    states: NDArray          # (n, 9)
    wind_fps: NDArray        # (n, 2)
    saturated: NDArray       # (n,) int: truth.SAT_BITS, 0 = free

    @property
    def end(self) -> NDArray:
        return self.states[-1]


def integrate(truth: TruthModel, wind: Wind, x: NDArray, command: NDArray, t: float,
              dt: float) -> Flown:
    """Fly ``command`` from ``x`` at time ``t`` for ``dt`` in ``truth.substep_s`` substeps."""
    n = max(int(round(dt / truth.substep_s)), 1)
    states, winds, flags = [], [], []
    for _ in range(n):
        winds.append(wind.velocity_fps())
        x, held = truth.step(x, command, wind.advance())
        states.append(x)
        flags.append(held)
    times = np.array([t + (i + 1) * dt / n for i in range(n)])
    return Flown(times, np.array(states), np.array(winds), np.array(flags, dtype=int))
