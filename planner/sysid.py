"""System identification of the §2.5 vehicle model (thesis §4.3.1's test functions).

The thesis's planner "provides the user with test functions that make the
helicopter fly a series of specified commands and store the corresponding
output states": that is how its LTI modes were found. Here:

- :func:`test_sequence`: scripted acceleration commands, one per planning step
  (steps, doublets or chirps per axis, amplitudes within the limits), from a
  hover with returns to hover, and a horizontal run-up past ``vlim`` so that
  every axis is also excited in cruise;
- :func:`fit_lags`: the first-order lag from commanded to actual acceleration,
  per axis group (horizontal: north and east together; vertical) and per mode
  (hover below ``vlim``, cruise above), by output-error least squares
  (scipy): the model a[k+1] = phi a[k] + (1 - phi) u[k], phi = exp(-dt / tau),
  is simulated from the commands and fitted to the measured accelerations. Each
  constant comes with a 95 % interval (from the Jacobian) and the axis's R²; a
  fit the data cannot support (too few samples in a mode, too little
  excitation, commands the envelope held) is flagged instead of returned.

Arrays in, frozen dataclasses out; no file is read here.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ..missions.params import VehicleParams
from ..terrain.world import World
from .monitor import clearances
from .records import Outcome, Samples
from .truth import TruthModel, Wind, integrate
from .vehicle import N_STATES, POS, VNE, VU, E, N, U

SIGNALS = ("step", "doublet", "chirp")
AXES = ("h", "z")
MIN_MODE_SAMPLES = 40          # per axis and mode: fewer cannot support a lag
MIN_EXCITATION_FPS2 = 0.3      # std of the command changes below this: nothing to fit
MAX_HELD_SHARE = 0.02          # share of samples the envelope may have held


@dataclass(frozen=True)
class Sequence:
    """Excitations (n, 3) north, east, up in ft/s^2, each held ``step_s`` from ``t_s[k]``,
    on top of a hold of the reference horizontal velocity ``v_ref_fps`` (n, 2) and of the
    start altitude (what the autopilot of a real test flight does between excitations)."""

    t_s: NDArray
    commands_fps2: NDArray
    v_ref_fps: NDArray
    step_s: float


def _shape(signal: str, n: int) -> NDArray:
    """A unit excitation of ``n`` command steps."""
    if signal == "step":
        return np.r_[np.ones(n // 2), np.zeros(n - n // 2)]
    if signal == "doublet":
        q = max(n // 4, 1)
        return np.r_[np.ones(q), -np.ones(q), np.zeros(n - 2 * q)]
    if signal == "chirp":
        k = np.arange(n)
        f = np.linspace(0.05, 0.35, n)                    # cycles per step (1 s): 0.05-0.35 Hz
        return np.sin(2 * np.pi * np.cumsum(f)) * (k < n - 4)
    raise ValueError(f"unknown signal {signal!r}; expected one of {', '.join(SIGNALS)}")


def test_sequence(v: VehicleParams, signal: str = "doublet", axes: tuple[str, ...] = AXES,
                  step_s: float = 1.0, repeats: int = 3, amplitude: float = 0.6) -> Sequence:
    """Hover excitations, a run-up past vlim, the same excitations in cruise, back to hover.

    Amplitudes are ``amplitude`` x the hover (horizontal) or the smaller vertical
    acceleration limit; the run-up accelerates north at the hover limit x
    ``amplitude`` until 2.5 vlim, and brakes back to rest at the end.
    """
    ah = amplitude * v.max_accel_h_hover_fps2
    az = amplitude * min(v.max_accel_z_fps2, -v.min_accel_z_fps2,
                         0.5 * min(v.max_speed_z_fps, -v.min_speed_z_fps))
    cruise_fps = 2.5 * v.vlim_fps
    blocks: list[tuple[NDArray, float]] = [(np.zeros((5, 3)), 0.0)]

    def excite(n: int, v_ref: float) -> None:
        for _ in range(repeats):
            for axis in ((0, 1) if "h" in axes else ()) + ((2,) if "z" in axes else ()):
                b = np.zeros((n, 3))
                b[:, axis] = (az if axis == 2 else ah) * _shape(signal, n)
                blocks.append((b, v_ref))

    excite(8, 0.0)
    run = int(np.ceil(cruise_fps / (ah * step_s))) + 4
    blocks.append((np.zeros((run, 3)), cruise_fps))               # into cruise, flying north
    excite(8, cruise_fps)
    blocks.append((np.zeros((run + 6, 3)), 0.0))                  # back to hover, at rest
    u = np.vstack([b for b, _ in blocks])
    v_ref = np.concatenate([np.full(len(b), r) for b, r in blocks])
    return Sequence(np.arange(len(u)) * step_s, u, np.column_stack([v_ref, np.zeros(len(u))]), step_s)


HOLD_GAIN_PER_S = 0.5           # velocity hold between excitations, (ft/s^2) per (ft/s)
ALT_GAIN_PER_S2 = 0.05          # altitude hold, (ft/s^2) per ft


def command(seq: Sequence, k: int, x: NDArray, alt_ref_ft: float, v: VehicleParams) -> NDArray:
    """Step ``k``'s command from state ``x``: the excitation on top of the holds, within the
    hover limits (so the envelope never has to hold it)."""
    u = seq.commands_fps2[k].copy()
    u[:2] += HOLD_GAIN_PER_S * (seq.v_ref_fps[k] - x[VNE])
    u[2] += -HOLD_GAIN_PER_S * x[VU] + ALT_GAIN_PER_S2 * (alt_ref_ft - x[U])
    h = float(np.hypot(u[0], u[1]))
    if h > v.max_accel_h_hover_fps2:
        u[:2] *= v.max_accel_h_hover_fps2 / h
    u[2] = float(np.clip(u[2], v.min_accel_z_fps2, v.max_accel_z_fps2))
    return u


@dataclass(frozen=True)
class LagFit:
    axis: str                    # h | z
    mode: str                    # hover | cruise
    tau_s: float | None          # None: the data cannot support it (see ``problem``)
    ci95_s: tuple[float, float] | None
    samples: int
    problem: str = ""


@dataclass(frozen=True)
class Fit:
    lags: tuple[LagFit, ...]
    r2: dict[str, float]                 # per axis group, over both modes
    residual_fps2: dict[str, NDArray]    # measured - modelled acceleration, per axis group
    modelled_fps2: dict[str, NDArray]

    def lag(self, axis: str, mode: str) -> LagFit:
        return next(f for f in self.lags if f.axis == axis and f.mode == mode)

    @property
    def problems(self) -> list[str]:
        return [f"{f.axis} {f.mode}: {f.problem}" for f in self.lags if f.problem]


def _simulate(u: NDArray, a0: float, cruise: NDArray, dt: NDArray, tau: tuple[float, float]) -> NDArray:
    phi = np.where(cruise, np.exp(-dt / tau[1]), np.exp(-dt / tau[0]))
    a = np.empty(len(u) + 1)
    a[0] = a0
    for k in range(len(u)):
        a[k + 1] = phi[k] * a[k] + (1.0 - phi[k]) * u[k]
    return a[1:]


def _fit_axis(name: str, u: NDArray, a: NDArray, cruise: NDArray, dt: NDArray, held: NDArray,
              guess_s: float) -> tuple[list[LagFit], float, NDArray, NDArray]:
    """One axis group: ``u``, ``a`` (m, n) for its m axes; returns fits, R², residual, model."""
    modes = (~cruise, cruise)
    problems = []
    for mode, sel in zip(("hover", "cruise"), modes):
        n = int(sel.sum())
        if n < MIN_MODE_SAMPLES:
            problems.append(f"{n} samples in {mode} (at least {MIN_MODE_SAMPLES} needed)")
        elif float(np.std(u[:, sel])) < MIN_EXCITATION_FPS2:
            problems.append(f"too little excitation in {mode} (command std below "
                            f"{MIN_EXCITATION_FPS2:g} ft/s^2)")
        elif held[sel].mean() > MAX_HELD_SHARE:
            problems.append(f"the envelope held {100 * held[sel].mean():.0f} % of the {mode} samples "
                            "(commands beyond the limits)")
        else:
            problems.append("")

    def residual(log_tau: NDArray) -> NDArray:
        tau = (float(np.exp(log_tau[0])), float(np.exp(log_tau[1])))
        return np.concatenate([_simulate(u[i], a[i, 0], cruise, dt, tau) - a[i, 1:]
                               for i in range(len(u))])

    r = least_squares(residual, np.log([guess_s, guess_s]), bounds=(np.log(0.02), np.log(30.0)))
    res = r.fun
    dof = max(len(res) - 2, 1)
    s2 = float(res @ res) / dof
    try:
        cov = np.linalg.inv(r.jac.T @ r.jac) * s2
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
    out = []
    for j, (mode, sel) in enumerate(zip(("hover", "cruise"), modes)):
        tau = float(np.exp(r.x[j]))
        half = 1.96 * float(np.sqrt(max(cov[j, j], 0.0)))
        bad = problems[j]
        out.append(LagFit(name, mode, None if bad else tau,
                          None if bad else (tau * np.exp(-half), tau * np.exp(half)), int(sel.sum()), bad))
    meas = a[:, 1:].ravel()
    r2 = 1.0 - float(res @ res) / max(float(((meas - meas.mean()) ** 2).sum()), 1e-12)
    model = meas + res
    return out, r2, (-res).reshape(len(u), -1), model.reshape(len(u), -1)


def fit_lags(t_s: NDArray, commands_fps2: NDArray, accel_fps2: NDArray, speed_h_fps: NDArray,
             vlim_fps: float, held: NDArray | None = None, axes: tuple[str, ...] = AXES,
             guess_s: float = 1.0) -> Fit:
    """Fit the lags from samples: times (n,), measured accelerations (n, 3) north/east/up,
    horizontal speed (n,), and ``commands_fps2`` (n, 3) the command held over the interval
    that ends at each sample (as the log's state messages hold it; the first one is not
    used); ``held``: (n,) bool, samples the envelope held. The mode of an interval is that
    of its start (the truth switches on the speed it starts from)."""
    t = np.asarray(t_s, float)
    u, a = np.asarray(commands_fps2, float), np.asarray(accel_fps2, float)
    if len(t) < 3:
        raise ValueError(f"{len(t)} samples: too short to fit anything")
    dt = np.diff(t)
    cruise = np.asarray(speed_h_fps, float)[:-1] > vlim_fps
    held_k = np.zeros(len(t) - 1, bool) if held is None else np.asarray(held, bool)[1:]
    lags, r2, resid, model = [], {}, {}, {}
    for name, cols in (("h", [0, 1]), ("z", [2])):
        if name not in axes:
            continue
        fits, r2[name], resid[name], model[name] = _fit_axis(
            name, u[1:, cols].T, a[:, cols].T, cruise, dt, held_k, guess_s)
        lags += fits
    return Fit(tuple(lags), r2, resid, model)


SAME_LAG_SHARE = 0.01         # hover and cruise lags closer than 1 % are one lag


def _same(a: LagFit, b: LagFit) -> bool:
    """Two fits the data does not tell apart: their 95 % intervals overlap, or they differ by
    less than :data:`SAME_LAG_SHARE` (noise-free data has intervals of no width)."""
    if a.tau_s is None or b.tau_s is None or not a.ci95_s or not b.ci95_s:
        return False
    overlap = a.ci95_s[0] <= b.ci95_s[1] and b.ci95_s[0] <= a.ci95_s[1]
    return overlap or abs(a.tau_s - b.tau_s) <= SAME_LAG_SHARE * 0.5 * (a.tau_s + b.tau_s)


def vehicle_overrides(fit: Fit) -> dict[str, float]:
    """The fitted lags as ``planner.vehicle`` keys (only those the data supports). Where
    an axis's hover and cruise lags are the same (:func:`_same`), the data does not tell
    the modes apart:
    one lag (their inverse-variance mean) and no cruise key, so the planner keeps one
    model for both modes rather than a distinction the flight did not show."""
    out: dict[str, float] = {}
    for axis, hover_key, cruise_key in (("h", "tau_h_s", "tau_h_cruise_s"), ("z", "tau_z_s", "tau_z_cruise_s")):
        fits = [f for f in fit.lags if f.axis == axis]
        if not fits:
            continue
        hover, cruise = (next((f for f in fits if f.mode == m), None) for m in ("hover", "cruise"))
        if hover is not None and cruise is not None and _same(hover, cruise):
            assert hover.tau_s is not None and cruise.tau_s is not None and hover.ci95_s and cruise.ci95_s
            wh = 1.0 / max((hover.ci95_s[1] - hover.ci95_s[0]) ** 2, 1e-12)
            wc = 1.0 / max((cruise.ci95_s[1] - cruise.ci95_s[0]) ** 2, 1e-12)
            out[hover_key] = round((wh * hover.tau_s + wc * cruise.tau_s) / (wh + wc), 4)
            continue
        for f, key in ((hover, hover_key), (cruise, cruise_key)):
            if f is not None and f.tau_s is not None:
                out[key] = round(f.tau_s, 4)
    return out


def observed_envelope(accel_fps2: NDArray, speed_h_fps: NDArray, speed_z_fps: NDArray,
                      vlim_fps: float) -> dict[str, float]:
    """The speeds and accelerations the flight reached, as ``planner.vehicle`` limits (what
    the vehicle was seen to do; the planner then never asks for more)."""
    a = np.asarray(accel_fps2, float)
    ah = np.hypot(a[:, 0], a[:, 1])
    hover = np.asarray(speed_h_fps, float) <= vlim_fps
    out = {"max_speed_h_fps": float(np.max(speed_h_fps)), "max_speed_z_fps": float(np.max(speed_z_fps)),
           "min_speed_z_fps": float(np.min(speed_z_fps)), "max_accel_z_fps2": float(a[:, 2].max()),
           "min_accel_z_fps2": float(a[:, 2].min())}
    if hover.any():
        out["max_accel_h_hover_fps2"] = float(ah[hover].max())
    if (~hover).any():
        out["max_accel_h_cruise_fps2"] = float(ah[~hover].max())
    return {k: round(v, 3) for k, v in out.items()}


def fly_sequence(world: World, seq: Sequence, seed: int = 0, hover_agl_ft: float = 200.0
                 ) -> Iterator[Samples | Outcome]:
    """The test flight in the closed-loop simulation: from a hover ``hover_agl_ft`` above the
    mission's start, each step's :func:`command` flown by the truth model (its lags, the
    envelope, wind and gusts of the mission's parameters, seeded), with clearances."""
    p = world.mission.params
    truth, wind = TruthModel.from_params(p), Wind(p, seed)
    x = np.zeros(N_STATES)
    x[POS] = world.position_ft(world.mission.start)
    ground = float(world.terrain.height_ft(x[N], x[E]))
    x[U] = ground + hover_agl_ft
    alt_ref = float(x[U])
    for k, t in enumerate(seq.t_s):
        u = command(seq, k, x, alt_ref, p.vehicle)
        flown = integrate(truth, wind, x, u, float(t), seq.step_s)
        x = flown.end
        c = clearances(world.env, flown.states)
        yield Samples(flown.t_s, flown.states, u, flown.wind_fps, "sysid", c.building_ft, c.zone_ft,
                      c.terrain_ft, flown.saturated)
    yield Outcome("completed", float(seq.t_s[-1] + seq.step_s), "test sequence flown")
