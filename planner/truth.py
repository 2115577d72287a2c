"""Truth dynamics of the closed loop: the §2.5 model integrated finer, plus wind.

Continuous model per axis: p' = v, v' = a + d, a' = (u - a) / tau, with the
truth's own lags (``truth_tau_*``: model mismatch when they differ from the
planner's). ``d`` is the wind's push on the horizontal axes,
``drag_per_s * wind`` (ft/s^2), with wind = steady + gusts. Gusts are a
first-order Gauss-Markov process per horizontal axis (std ``gust_fps``,
correlation time ``gust_tau_s``), drawn from a seeded generator, so a seed
fixes the whole disturbance history. Each substep is integrated exactly
(zero-order hold on u and d) with the matrix exponential.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..missions.params import Params
from .vehicle import continuous, discretize


@dataclass(frozen=True)
class TruthModel:
    phi_hover: NDArray       # (9, 9) over one substep
    gam_hover: NDArray       # (9, 5): columns u (3) then d (2)
    phi_cruise: NDArray
    gam_cruise: NDArray
    substep_s: float
    vlim_fps: float

    @classmethod
    def from_params(cls, p: Params) -> "TruthModel":
        v, s = p.vehicle, p.simulation
        tau_h = s.truth_tau_h_s or v.tau_h_s
        tau_z = s.truth_tau_z_s or v.tau_z_s
        tau_hc = s.truth_tau_h_s or v.tau_h_cruise_s or v.tau_h_s
        tau_zc = s.truth_tau_z_s or v.tau_z_cruise_s or v.tau_z_s
        hover = _discrete(tau_h, tau_z, s.substep_s)
        cruise = _discrete(tau_hc, tau_zc, s.substep_s)
        return cls(*hover, *cruise, s.substep_s, v.vlim_fps)

    def step(self, x: NDArray, u: NDArray, d: NDArray) -> NDArray:
        hover = float(np.hypot(x[3], x[4])) <= self.vlim_fps
        phi, gam = (self.phi_hover, self.gam_hover) if hover else (self.phi_cruise, self.gam_cruise)
        return phi @ x + gam @ np.concatenate([u, d])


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
