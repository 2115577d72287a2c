"""``ctgplan validate``: the checks before flight, every problem at once."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import typer

from .context import guarded, run_context
from .exit_codes import ExitCode


def format_findings(path: Path, findings) -> list[str]:
    return [f"{path}: {f.severity}: {f.where}.{f.field}: {f.message}" for f in findings]


def check(mission_file: Path):
    """(mission, world, findings) of a mission file (raises on an unreadable file)."""
    from ..missions.loader import load_mission  # heavy: not for --help
    from ..planner.validate import validate as run_checks
    from ..terrain.world import World

    mission = load_mission(mission_file)
    world = World.from_mission(mission)
    return mission, world, run_checks(world)


def validate(
    ctx: typer.Context,
    mission_file: Path = typer.Argument(..., metavar="MISSION", help="Mission YAML file."),
    as_json: bool = typer.Option(False, "--json", help="Print the findings as JSON."),
    strict: bool = typer.Option(False, "--strict", help="Warnings fail too."),
) -> None:
    """Check a mission before flying it: waypoints, legs, CTG routes, take-off and landing.

    Errors: a waypoint or the start inside a building or no-fly zone, below the
    ground or off the terrain; a straight leg (types 0, 3) crossing an obstacle or
    the terrain; a goal no CTG node can reach or a window too large; a take-off
    from the air, or no take-off from the ground. Warnings: straight legs close to
    obstacles or the ground (away from take-off and landing). Exit 0 clean, 4 with
    errors (or warnings with --strict), 2 for a file that is not a valid mission.

    Examples:

        ctgplan validate missions/examples/jacksboro.yaml

        ctgplan validate my_mission.yaml --json --strict
    """

    run = run_context(ctx)
    with guarded(run):
        _, _, findings = check(mission_file)
    errors = [f for f in findings if f.severity == "error"]
    warnings = [f for f in findings if f.severity == "warning"]
    if as_json:
        typer.echo(json.dumps({"mission": str(mission_file), "errors": len(errors),
                               "warnings": len(warnings), "findings": [asdict(f) for f in findings]},
                              indent=2))
    else:
        for line in format_findings(mission_file, findings):
            typer.echo(line, err=True)
        run.echo(f"{mission_file}: {len(errors)} errors, {len(warnings)} warnings")
    raise typer.Exit(ExitCode.REFUSED if errors or (strict and warnings) else ExitCode.OK)
