"""The report of a system-identification fit: measured against modelled acceleration, the
residuals, the fitted step responses (PNG each) and a page with the constants."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ...planner.sysid import Fit
from ..files.outputs import ensure_folder, locked_folder, write_bytes
from .ctg_figures import save

AXIS_LABELS = {"h": "horizontal (north, east)", "z": "vertical"}


def _fit_figure(fit: Fit, t_s: np.ndarray, name: str) -> Figure:
    fig = Figure(figsize=(10, 3.2 * len(fit.r2)))
    axs = np.atleast_1d(fig.subplots(len(fit.r2), 1, sharex=True))
    for ax, (axis, r2) in zip(axs, fit.r2.items()):
        meas = fit.modelled_fps2[axis] + fit.residual_fps2[axis]
        for i in range(len(meas)):
            ax.plot(t_s[1:], meas[i], lw=0.6, color="#969696", label="measured" if i == 0 else None)
            ax.plot(t_s[1:], fit.modelled_fps2[axis][i], lw=1.0, color="#2c7bb6",
                    label="model" if i == 0 else None)
        ax.set_ylabel("ft/s²")
        ax.set_title(f"{name}: {AXIS_LABELS[axis]} acceleration, R² {r2:.3f}", fontsize=9)
        ax.legend(loc="upper right", fontsize=7)
    axs[-1].set_xlabel("time (s)")
    return fig


def _residual_figure(fit: Fit, t_s: np.ndarray) -> Figure:
    fig = Figure(figsize=(10, 3.0))
    ax = fig.add_subplot()
    names = {"h": ("north", "east"), "z": ("up",)}
    for axis, res in fit.residual_fps2.items():
        for name, row in zip(names[axis], res):
            ax.plot(t_s[1:], row, lw=0.6, label=name)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("ft/s²")
    ax.set_title("residual: measured - model", fontsize=9)
    ax.legend(fontsize=7)
    return fig


def _step_figure(fit: Fit) -> Figure:
    fig = Figure(figsize=(6, 3.5))
    ax = fig.add_subplot()
    t = np.linspace(0.0, 6.0, 200)
    for f in fit.lags:
        if f.tau_s is not None:
            ax.plot(t, 1.0 - np.exp(-t / f.tau_s), label=f"{f.axis} {f.mode}: tau {f.tau_s:.2f} s")
    ax.set_xlabel("time after a unit step command (s)")
    ax.set_ylabel("acceleration / command")
    ax.set_title("fitted step responses", fontsize=9)
    ax.legend(fontsize=7)
    return fig


def write_fit_report(fit: Fit, t_s: np.ndarray, accel_fps2: np.ndarray, out: Path, name: str) -> Path:
    """``out/index.html`` and its PNGs (written under the folder's lock)."""
    folder = ensure_folder(Path(out))
    with locked_folder(folder, "sysid report"):
        save(_fit_figure(fit, t_s, name), folder / "fit.png")
        save(_residual_figure(fit, t_s), folder / "residuals.png")
        save(_step_figure(fit), folder / "step_responses.png")
        rows = "".join(
            f"<tr><td>{f.axis}</td><td>{f.mode}</td><td>{'-' if f.tau_s is None else f'{f.tau_s:.3f} s'}</td>"
            f"<td>{'-' if f.ci95_s is None else f'{f.ci95_s[0]:.3f} - {f.ci95_s[1]:.3f} s'}</td>"
            f"<td>{f.samples}</td><td>{html.escape(f.problem)}</td></tr>" for f in fit.lags)
        r2 = ", ".join(f"{AXIS_LABELS[k]} {v:.4f}" for k, v in fit.r2.items())
        page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>sysid fit: {html.escape(name)}"
                "</title></head><body style='font-family:sans-serif'>"
                f"<h1>System identification: {html.escape(name)}</h1><p>R²: {html.escape(r2)}</p>"
                "<table border=1 cellpadding=4><tr><th>axis</th><th>mode</th><th>lag</th><th>95 %</th>"
                f"<th>samples</th><th>problem</th></tr>{rows}</table>"
                "<img src='fit.png' alt='fit'><img src='residuals.png' alt='residuals'>"
                "<img src='step_responses.png' alt='step responses'></body></html>")
        write_bytes(folder / "index.html", page)
    return folder / "index.html"
