"""``ctgplan sysid test|fit``: fly the thesis's test functions, fit the vehicle model."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..missions.errors import InputError
from .context import guarded, run_context

app = typer.Typer(help="System identification: fly test sequences (thesis §4.3.1), fit the §2.5 lags.",
                  no_args_is_help=True)

SIGNALS = ("step", "doublet", "chirp")


def _axes(text: str) -> tuple[str, ...]:
    axes = tuple(a.strip() for a in text.split(",") if a.strip())
    if not axes or any(a not in ("h", "z") for a in axes):
        raise InputError(f"--axes {text!r}: expected h, z or h,z")
    return axes


@app.command("test")
def test(
    ctx: typer.Context,
    mission_file: Path = typer.Argument(..., metavar="MISSION", help="Mission YAML (start, vehicle, terrain)."),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder (run.mcap, sequence.csv)."),
    axes: str = typer.Option("h,z", "--axes", help="Axes to excite: h, z or h,z."),
    signal: str = typer.Option("doublet", "--signal", help="step, doublet or chirp."),
    seed: int = typer.Option(0, "--seed", min=0, max=2**32 - 1, help="Seed of the gusts."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an earlier test in --out."),
) -> None:
    """Fly scripted acceleration commands (the thesis's test functions) and log them.

    From a hover 200 ft above the mission's start: per axis, excitations in hover,
    a run-up past vlim, the same excitations in cruise, back to rest; amplitudes
    within the vehicle's limits, a velocity and altitude hold between them.
    Writes OUT/run.mcap (a ctgplan log) and OUT/sequence.csv (t_s, the commands
    per axis and the reference velocity: the sequence a real vehicle can fly).

    Examples:

        ctgplan sysid test missions/examples/city_block.yaml --out out/sysid

        ctgplan sysid test mission.yaml -o out/z --axes z --signal chirp
    """
    from ..reports.commands.sysid import sysid_test

    run = run_context(ctx)
    with guarded(run):
        if signal not in SIGNALS:
            raise InputError(f"--signal {signal!r}: expected one of {', '.join(SIGNALS)}")
        got = sysid_test(mission_file, out, signal, _axes(axes), seed, overwrite)
    run.echo(f"flew {got.steps} test steps ({got.duration_s:.0f} s): wrote {got.log} and {got.sequence}")


@app.command("fit")
def fit(
    ctx: typer.Context,
    data: Path = typer.Argument(..., metavar="DATA", help="A ctgplan log (.mcap) or a CSV (see the README)."),
    out: Path = typer.Option(..., "--out", "-o", metavar="PARAMS.yaml", help="The vehicle parameter file."),
    report: Optional[Path] = typer.Option(None, "--report", metavar="DIR", help="Write a report (HTML, PNG)."),
    axes: str = typer.Option("h,z", "--axes", help="Axes to fit: h, z or h,z."),
    vlim_fps: Optional[float] = typer.Option(None, "--vlim-fps", min=0.0,
                                             help="Hover/cruise split, ft/s (default: the log's)."),
    envelope: bool = typer.Option(False, "--envelope", help="Also write the speeds and accelerations "
                                  "the flight reached as the vehicle's limits."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing PARAMS.yaml."),
) -> None:
    """Fit the lags of the vehicle model (hover and cruise, per axis) to flight data.

    Least squares on the first-order lag from commanded to measured acceleration;
    each constant with its 95 % interval and the R² per axis. Data that cannot
    support a constant (too short, too little excitation, commands the envelope
    held) is an error naming why, and nothing is written. The output is a
    vehicle file for a mission's ``vehicle: PARAMS.yaml``.

    Examples:

        ctgplan sysid fit out/sysid/run.mcap --out vehicle.yaml --report out/sysid/fit

        ctgplan sysid fit flight.csv -o vehicle.yaml --vlim-fps 16.4
    """
    from ..reports.commands.sysid import sysid_fit

    run = run_context(ctx)
    with guarded(run):
        got = sysid_fit(data, out, report, _axes(axes), vlim_fps, overwrite, envelope)
    for f in got.fit.lags:
        if f.tau_s is not None and f.ci95_s is not None:
            run.echo(f"{f.axis} {f.mode}: tau {f.tau_s:.3f} s (95 % {f.ci95_s[0]:.3f}-{f.ci95_s[1]:.3f} s, "
                     f"{f.samples} samples)")
    run.echo("R2 " + ", ".join(f"{k} {v:.4f}" for k, v in got.fit.r2.items())
             + f"; wrote {got.params_file}" + (f" and {got.report}" if got.report else ""))
