"""``sysid test`` and ``sysid fit``: the thesis's test functions and the fit of the §2.5 lags.

``test`` flies the scripted sequence (``planner.sysid``) in the closed-loop
simulation and writes ``DIR/run.mcap`` (a ctgplan log: ``fit`` and ``report``
read it) and ``DIR/sequence.csv`` (time, excitation per axis, reference
velocity: what a real vehicle's autopilot would fly). ``fit`` reads a ctgplan
log or a CSV (columns below), fits the lags and writes a ``vehicle:`` parameter
file, with an optional report. Every file is written whole under a temporary
name in a locked folder; a fit the data cannot support writes nothing.

CSV columns (a header row; feet or metres by suffix): ``t_s``; the commanded
accelerations ``u_north_fps2, u_east_fps2, u_up_fps2`` (or ``_mps2``); the
measured ``a_north_fps2, a_east_fps2, a_up_fps2`` (or ``_mps2``), or, when
there are none, the velocities ``v_north_fps, v_east_fps, v_up_fps`` (or
``_mps``), differentiated (Savitzky-Golay); optional ``held`` (1 where the
vehicle's envelope limited the command).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ...missions.errors import InputError
from ...missions.geodesy import FT_PER_M
from ...missions.inputs import printable, read_text_capped
from ...missions.loader import load_mission
from ...missions.params import PARAMETER_SETS
from ...planner.sysid import (
    AXES,
    Fit,
    fit_lags,
    fly_sequence,
    observed_envelope,
    test_sequence,
    vehicle_overrides,
)
from ...terrain.world import World
from ..files.outputs import check_output_file, ensure_folder, locked_file, locked_folder, write_bytes
from ..log import topics as lt
from ..log.messages import rows
from ..log.reader import read_log
from ..log.writer import RunLog
from .fly import check_out

MAX_CSV_BYTES = 256 * 1024 * 1024


@dataclass(frozen=True)
class TestRun:
    log: Path
    sequence: Path
    steps: int
    duration_s: float


def sysid_test(mission_file: Path, out: Path, signal: str = "doublet", axes: tuple[str, ...] = AXES,
               seed: int = 0, overwrite: bool = False) -> TestRun:
    mission = load_mission(mission_file)
    world = World.from_mission(mission)
    seq = test_sequence(mission.params.vehicle, signal, axes)
    with locked_folder(out, f"sysid test {mission_file}"):
        check_out(out, overwrite)
        log = RunLog(out / "run.mcap", world, {"mission": mission.name, "seed": seed, "sysid": signal,
                                                "axes": ",".join(axes)})
        try:
            for r in fly_sequence(world, seq, seed):
                log.write(r)
        finally:
            log.finish()
        buf = io.StringIO(newline="")
        w = csv.writer(buf)
        w.writerow(["t_s", "u_north_fps2", "u_east_fps2", "u_up_fps2", "v_ref_north_fps", "v_ref_east_fps"])
        for t, u, v in zip(seq.t_s, seq.commands_fps2, seq.v_ref_fps):
            w.writerow([f"{t:.3f}", *(f"{x:.4f}" for x in u), *(f"{x:.4f}" for x in v)])
        write_bytes(out / "sequence.csv", buf.getvalue())
    return TestRun(out / "run.mcap", out / "sequence.csv", len(seq.t_s), float(seq.t_s[-1] + seq.step_s))


@dataclass(frozen=True)
class FlightData:
    t_s: np.ndarray
    commands_fps2: np.ndarray
    accel_fps2: np.ndarray
    speed_h_fps: np.ndarray
    held: np.ndarray
    vlim_fps: float
    speed_z_fps: np.ndarray


def _from_log(path: Path) -> FlightData:
    data = read_log(path)
    states = data.messages(lt.STATE)
    if not states:
        raise InputError(f"{path}: the log holds no truth samples")
    t = np.concatenate([m["t_s"] for m in states])
    x = np.concatenate([rows(m) for m in states])
    u = np.concatenate([np.tile(m["command_fps2"], (len(m["t_s"]), 1)) for m in states])
    held = np.concatenate([np.asarray(m.get("saturated") or np.zeros(len(m["t_s"])), int) != 0 for m in states])
    try:
        vlim = float(json.loads(data.attachments[lt.PARAMS_ATTACHMENT])["vehicle"]["vlim_fps"])
    except (KeyError, ValueError, TypeError):
        vlim = PARAMETER_SETS["renegade"].vehicle.vlim_fps
    return FlightData(t, u, x[:, 6:9], np.hypot(x[:, 3], x[:, 4]), held, vlim, x[:, 5])


def _column(table: dict[str, np.ndarray], name: str, path: Path) -> np.ndarray | None:
    """``name`` (feet) or its metre twin, in feet; None when neither is there."""
    if name in table:
        return table[name]
    metric = name.replace("_fps2", "_mps2").replace("_fps", "_mps")
    return table[metric] * FT_PER_M if metric in table else None


MIN_ROWS = 20            # fewer samples than a lag's settling: nothing to fit
MAX_TIME_S = 1e10        # a Unix time in seconds fits
MAX_VALUE = 1e5          # ft/s, ft/s^2 (or m): no helicopter's


def _from_csv(path: Path, vlim_fps: float) -> FlightData:
    text = read_text_capped(path, MAX_CSV_BYTES, "CSV file")
    reader = csv.reader(io.StringIO(text))
    head = [h.strip() for h in next(reader, [])]
    try:
        values = np.array([[float(v) for v in row] for row in reader if row], float)
    except ValueError as exc:
        raise InputError(f"{path}: not a table of numbers after its header: {exc}") from None
    if values.ndim != 2 or values.shape[1] != len(head):
        raise InputError(f"{path}: every row needs {len(head)} values (its header's columns)")
    table = {h: values[:, i] for i, h in enumerate(head)}
    if "t_s" not in table:
        raise InputError(f"{path}: no t_s column")
    t = table["t_s"]
    if len(t) < MIN_ROWS:
        raise InputError(f"{path}: {len(t)} rows: too short, a fit needs at least {MIN_ROWS}")
    if not np.isfinite(values).all():
        raise InputError(f"{path}: a value is not a finite number (nan or inf)")
    others = [i for i, h in enumerate(head) if h != "t_s"]
    if np.abs(t).max() > MAX_TIME_S or (others and np.abs(values[:, others]).max() > MAX_VALUE):
        raise InputError(f"{path}: a value is out of any sensible range (time within "
                         f"{MAX_TIME_S:g} s, the others within {MAX_VALUE:g})")
    if not (np.diff(t) > 0).all():
        k = int(np.argmax(np.diff(t) <= 0)) + 2
        raise InputError(f"{path}: t_s must increase from row to row (data row {k}: "
                         f"{t[k - 1]:g} after {t[k - 2]:g})")
    u = _triple(table, "u_{}_fps2", path)
    if u is None:
        raise InputError(f"{path}: needs u_north_fps2, u_east_fps2, u_up_fps2 (or _mps2)")
    a, vel = _triple(table, "a_{}_fps2", path), _triple(table, "v_{}_fps", path)
    if a is None:
        if vel is None:
            raise InputError(f"{path}: needs a_north_fps2, a_east_fps2, a_up_fps2 or v_north_fps, "
                             "v_east_fps, v_up_fps (or their metre columns)")
        from scipy.signal import savgol_filter
        a = savgol_filter(vel, 7, 2, deriv=1, delta=float(np.median(np.diff(t))), axis=0)
    speed = np.hypot(vel[:, 0], vel[:, 1]) if vel is not None else np.zeros(len(t))
    vz = vel[:, 2] if vel is not None else np.zeros(len(t))
    held = table.get("held", np.zeros(len(t))) != 0
    return FlightData(t, u, a, speed, held, vlim_fps, vz)


def _triple(table: dict[str, np.ndarray], pattern: str, path: Path) -> np.ndarray | None:
    """The north, east and up columns of ``pattern`` as (n, 3) feet; None when one is missing."""
    cols = [_column(table, pattern.format(a), path) for a in ("north", "east", "up")]
    found = [c for c in cols if c is not None]
    return np.column_stack(found) if len(found) == 3 else None


@dataclass(frozen=True)
class FitResult:
    fit: Fit
    params_file: Path
    overrides: dict[str, float]
    report: Path | None


def sysid_fit(data: Path, out: Path, report: Path | None = None, axes: tuple[str, ...] = AXES,
              vlim_fps: float | None = None, overwrite: bool = False, envelope: bool = False) -> FitResult:
    data = Path(data)
    if not data.is_file():
        raise InputError(f"{data}: no such file")
    check_output_file(out, overwrite)               # refused before the data is read
    if report is not None:                          # and the report's folder, before the fit
        ensure_folder(Path(report), "--report")
    s = _from_csv(data, vlim_fps or PARAMETER_SETS["renegade"].vehicle.vlim_fps) \
        if data.suffix.lower() == ".csv" else _from_log(data)
    if vlim_fps is not None:
        s = FlightData(s.t_s, s.commands_fps2, s.accel_fps2, s.speed_h_fps, s.held, vlim_fps, s.speed_z_fps)
    try:
        fit = fit_lags(s.t_s, s.commands_fps2, s.accel_fps2, s.speed_h_fps, s.vlim_fps, s.held, axes)
    except ValueError as exc:
        raise InputError(f"{data}: {exc}") from None
    if fit.problems:
        raise InputError(f"{data}: the data cannot support the fit: " + "; ".join(fit.problems))
    overrides = vehicle_overrides(fit)
    if envelope:                       # the observed envelope as the vehicle's limits
        overrides |= observed_envelope(s.accel_fps2, s.speed_h_fps, s.speed_z_fps, s.vlim_fps)
    overrides = {str(k): float(v) for k, v in overrides.items()}     # numpy scalars: plain floats
    header = "".join(f"# {f.axis} {f.mode}: tau {f.tau_s:.3f} s (95 % {f.ci95_s[0]:.3f}-{f.ci95_s[1]:.3f}), "
                     f"{f.samples} samples\n" for f in fit.lags if f.tau_s is not None and f.ci95_s)
    header += "".join(f"# R2 {k}: {v:.4f}\n" for k, v in fit.r2.items())
    text = (f"# ctgplan sysid fit of {printable(data.name)}: a vehicle parameter file "
            f"(vehicle: {printable(out.name)})\n"
            + header + yaml.safe_dump({"vehicle": overrides}, sort_keys=False))
    with locked_file(out, overwrite, "sysid fit"):   # checked again, held until the rename
        write_bytes(out, text)
    page = None
    if report is not None:
        from ..drawing.sysid_report import write_fit_report
        page = write_fit_report(fit, s.t_s, s.accel_fps2, report, data.name)
    return FitResult(fit, out, overrides, page)
