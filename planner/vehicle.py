"""The vehicle model of thesis §2.5: positions, velocities and accelerations.

State (9): north, east, up positions (ft); their velocities (ft/s); their
accelerations (ft/s^2). Inputs (3): acceleration commands, each followed by
the acceleration through a first-order lag 1 / (tau s + 1) (tau_h for the
horizontal axes, tau_z for the vertical one).

Continuous dynamics ``x' = A x + B u`` with::

    p' = v,   v' = a,   a' = (u - a) / tau

discretized **exactly** for the planning step (zero-order hold on u): the
matrix exponential of [[A, B], [0, 0]] dt gives (Ad, Bd), so the plan's states
are the true states of the model at the step times, not a first-order Euler
approximation. Hover and cruise are two such LTI modes (their lags may
differ); the horizontal acceleration limit depends on the mode (§2.4.2).

Beyond the thesis, a model may carry a ``drift``: the per-step effect of an
estimated constant horizontal acceleration disturbance d (v' = a + d, the
wind's push), so that the plan's dynamics are affine, x+ = A x + B u + c
(:meth:`VehicleModel.with_disturbance`; offset-free tracking, ``milp.disturbance_gain``).

Index names (``N, E, U, VN, VE, VU, AN, AE, AU``) replace magic slices.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from ..missions.params import MilpParams, VehicleParams

N, E, U, VN, VE, VU, AN, AE, AU = range(9)
POS, VEL, ACC = slice(0, 3), slice(3, 6), slice(6, 9)
NE, VNE, ANE = slice(0, 2), slice(3, 5), slice(6, 8)      # the horizontal parts
N_STATES, N_INPUTS = 9, 3
MIN_DISTURBANCE_FPS2 = 1e-3     # 0.1 ft over a 15 s horizon: less is not a disturbance


def effective_disturbance(accel_h_fps2: NDArray) -> NDArray:
    """The disturbance a model carries: zero below :data:`MIN_DISTURBANCE_FPS2`."""
    d = np.asarray(accel_h_fps2, float)
    return np.zeros_like(d) if float(np.linalg.norm(d)) < MIN_DISTURBANCE_FPS2 else d


def continuous(tau_h_s: float, tau_z_s: float, axes: int = 3) -> tuple[NDArray, NDArray]:
    """(A, B) of the lagged triple integrator on ``axes`` axes (the last one vertical)."""
    lag = np.array([tau_h_s] * (axes - 1) + [tau_z_s])
    a = np.zeros((3 * axes, 3 * axes))
    b = np.zeros((3 * axes, axes))
    eye = np.eye(axes)
    a[0:axes, axes:2 * axes] = eye
    a[axes:2 * axes, 2 * axes:] = eye
    a[2 * axes:, 2 * axes:] = -np.diag(1.0 / lag)
    b[2 * axes:, :] = np.diag(1.0 / lag)
    return a, b


def discretize(a: NDArray, b: NDArray, dt_s: float) -> tuple[NDArray, NDArray]:
    """Exact zero-order-hold discretization: expm([[A, B], [0, 0]] * dt)."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    phi = expm(aug * dt_s)
    return phi[:n, :n], phi[:n, n:]


@dataclass(frozen=True)
class Mode:
    """One LTI mode: discrete (A, B) and its horizontal acceleration limit."""

    a: NDArray
    b: NDArray
    max_accel_h_fps2: float


@dataclass(frozen=True)
class VehicleModel:
    """Hover and cruise modes plus the limits the MILP enforces (soft)."""

    hover: Mode
    cruise: Mode
    dt_s: float
    vlim_fps: float
    max_speed_h_fps: float
    min_speed_z_fps: float
    max_speed_z_fps: float
    min_accel_z_fps2: float
    max_accel_z_fps2: float
    axes: int = 3
    speed_table: tuple[tuple[float, ...], tuple[float, ...]] = field(default=((0.0,), (1e9,)))
    drift: NDArray | None = None     # (n,) per-step state change of an estimated disturbance
    wind_error_fps: float = 0.0      # how far the wind the drift implies may be off, ft/s

    def with_disturbance(self, accel_h_fps2: NDArray, wind_error_fps: float = 0.0
                         ) -> VehicleModel:
        """This model with a constant horizontal acceleration disturbance (wind's push) added
        to v' = a: over one step it moves the velocities by d dt and the positions by
        d dt^2 / 2, in both modes (the lag of a does not see it). Below
        :data:`MIN_DISTURBANCE_FPS2` (the rounding of a calm flight's predictions): the
        model itself. ``wind_error_fps``: how far the wind may be from the estimate's (the
        gusts it has not caught up with), kept off the airspeed
        (:meth:`ground_speed_cap_fps`)."""
        d = effective_disturbance(accel_h_fps2)
        if not np.any(d):
            return replace(self, drift=None, wind_error_fps=0.0)
        ax, dt = self.axes, self.dt_s
        drift = np.zeros(3 * ax)
        drift[:ax - 1] = d[:ax - 1] * dt * dt / 2
        drift[ax:2 * ax - 1] = d[:ax - 1] * dt
        return replace(self, drift=drift, wind_error_fps=max(float(wind_error_fps), 0.0))

    @classmethod
    def from_params(cls, v: VehicleParams, milp: MilpParams, axes: int = 3) -> VehicleModel:
        """The model of ``v`` for a planning step of ``milp.step_s`` (axes 3, or 2 for contour)."""
        hover = discretize(*continuous(v.tau_h_s, v.tau_z_s, axes), milp.step_s)
        cruise = discretize(*continuous(v.tau_h_cruise_s or v.tau_h_s,
                                        v.tau_z_cruise_s or v.tau_z_s, axes), milp.step_s)
        return cls(Mode(*hover, v.max_accel_h_hover_fps2), Mode(*cruise, v.max_accel_h_cruise_fps2),
                   milp.step_s, v.vlim_fps, v.max_speed_h_fps, v.min_speed_z_fps,
                   v.max_speed_z_fps, v.min_accel_z_fps2, v.max_accel_z_fps2, axes,
                   (tuple(v.speed_table_ft), tuple(v.speed_table_fps)))

    @property
    def n_states(self) -> int:
        return 3 * self.axes

    @property
    def n_inputs(self) -> int:
        return self.axes

    @property
    def modes_coincide(self) -> bool:
        """Hover and cruise are the same LTI pair with the same limits: no mode binaries needed."""
        return (np.array_equal(self.hover.a, self.cruise.a)
                and np.array_equal(self.hover.b, self.cruise.b)
                and self.hover.max_accel_h_fps2 == self.cruise.max_accel_h_fps2)

    def speed_limit_fps(self, distance_ft: float) -> float:
        """The §2.4.1 table: speed limit for a local waypoint ``distance_ft`` away."""
        d, v = self.speed_table
        return float(np.interp(distance_ft, d, v))

    @property
    def push_h_fps2(self) -> NDArray:
        """The estimated disturbance the model carries, per horizontal axis, ft/s^2."""
        if self.drift is None:
            return np.zeros(self.axes - 1)
        return self.drift[self.axes:2 * self.axes - 1] / self.dt_s

    @property
    def push_fps2(self) -> float:
        """The magnitude of the estimated disturbance the model carries, ft/s^2 (0: none)."""
        return float(np.linalg.norm(self.push_h_fps2))

    def braking_fps2(self, accel_fps2: float, heading_ne: NDArray | None = None) -> float:
        """A braking of ``accel_fps2`` with the estimated disturbance's push, never under a
        quarter of it. Moving along ``heading_ne`` (a unit vector), the push across it takes
        its share of the acceleration circle and the push along it adds to the speed (a
        tailwind) or takes from it (a headwind); without a heading, the push counts
        against the braking from any side."""
        push = self.push_h_fps2
        if heading_ne is None or not np.any(push):
            return max(accel_fps2 - self.push_fps2, 0.25 * accel_fps2)
        h = np.asarray(heading_ne, float)
        along = float(push @ h)
        across = float(np.hypot(*(push - along * h)))
        left = float(np.sqrt(max(accel_fps2 * accel_fps2 - across * across, 0.0)))
        return max(left - along, 0.25 * accel_fps2)

    def ground_speed_cap_fps(self, drag_per_s: float, heading_ne: NDArray | None = None) -> float:
        """The horizontal ground speed that keeps the airspeed within ``max_speed_h_fps``, in
        the wind w the estimated push implies (the truth's push is drag x wind). Along
        ``heading_ne`` (a unit vector): the speed s with |s u - w| = the limit, u . w +
        sqrt(limit^2 - |w across u|^2), at most the limit itself (a tailwind does not
        raise the ground speed limit); without a heading, on any heading: the limit less
        |w|. Never under ``vlim_fps``. A helicopter's speed limit is an airspeed limit:
        into a 20 ft/s headwind a ground speed at the limit is 1.15 times it through the
        air. No push (calm air, or ``disturbance_gain`` 0) or no drag: the limit.

        The wind may be ``wind_error_fps`` off the estimate (gusts it has not caught up
        with): the airspeed is then held within the limit less that, which keeps it
        within the limit for any wind that close (|s u - w| <= |s u - w_est| + error)."""
        vmax = self.max_speed_h_fps
        if drag_per_s <= 0 or self.drift is None:
            return vmax
        wind = self.push_h_fps2 / drag_per_s
        air = max(vmax - self.wind_error_fps, self.vlim_fps)
        if heading_ne is None:
            return max(air - float(np.linalg.norm(wind)), self.vlim_fps)
        along = float(wind @ np.asarray(heading_ne, float))
        across2 = max(float(wind @ wind) - along * along, 0.0)
        s = along + float(np.sqrt(max(air * air - across2, 0.0)))
        return float(np.clip(s, self.vlim_fps, vmax))

    def step(self, x: NDArray, u: NDArray, hover: bool) -> NDArray:
        m = self.hover if hover else self.cruise
        nxt = m.a @ x + m.b @ u
        return nxt if self.drift is None else nxt + self.drift

    def simulate(self, x0: NDArray, inputs: NDArray, hover: NDArray | None = None) -> NDArray:
        """(H+1, n) states from ``x0`` under ``inputs`` (H, m); modes per step
        (default: chosen from the horizontal speed against vlim)."""
        xs = [np.asarray(x0, float)]
        for t, u in enumerate(np.asarray(inputs, float)):
            h = bool(hover[t]) if hover is not None else self.is_hover(xs[-1])
            xs.append(self.step(xs[-1], u, h))
        return np.array(xs)

    def is_hover(self, x: NDArray) -> bool:
        """Hover when the horizontal speed is at most vlim (the exact norm)."""
        ax = self.axes
        return float(np.linalg.norm(x[ax:2 * ax - 1])) <= self.vlim_fps


def vehicle_lag_s(vehicle: VehicleModel, vertical: bool = True) -> float:
    """The vertical (or horizontal) command lag of the model, s (from its discrete pole)."""
    k = 3 * vehicle.axes - 1 if vertical else 2 * vehicle.axes
    alpha = float(vehicle.hover.a[k, k])
    return float(-vehicle.dt_s / np.log(alpha)) if 0 < alpha < 1 else 0.0
