"""``ctgplan schema``: the mission file's JSON Schema, for editors."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .context import guarded, run_context


def schema(
    ctx: typer.Context,
    out: Path = typer.Option(Path("-"), "--out", "-o", metavar="FILE",
                             help="The schema file to write; - (the default) for standard output."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing FILE."),
) -> None:
    """Write the JSON Schema of mission files (every field, its type, bounds and default).

    Editors complete and check a mission with it: put the file beside your missions and
    start each with the line

        # yaml-language-server: $schema=mission.schema.json

    Examples:

        ctgplan schema --out mission.schema.json

        ctgplan schema | jq '.properties | keys'
    """
    from ..reports.commands.schema import schema_text, write_schema

    run = run_context(ctx)
    with guarded(run):
        if out == Path("-"):
            sys.stdout.write(schema_text())
            return
        path = write_schema(out, overwrite)
    run.echo(f"wrote {path} (JSON Schema of mission files)")
