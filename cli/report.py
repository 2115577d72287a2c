"""``ctgplan report``: HTML and PNG reports from run logs."""

from __future__ import annotations

from pathlib import Path

import typer

from .context import guarded, run_context
from .exit_codes import ExitCode


def report(
    ctx: typer.Context,
    logs: list[Path] = typer.Argument(..., metavar="RUN.mcap|RUN_DIR ...",
                                      help="Logs (or run folders) to report; several -> a comparison."),
    out: Path = typer.Option(Path("out/report"), "--out", "-o", help="Output folder."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing report."),
) -> None:
    """Write OUT/index.html (self-contained) and one PNG per figure, from logs alone.

    Exit codes: 0 every log reported, 2 a file is not a ctgplan log (the others
    are still reported) or OUT holds a report and --overwrite is missing.

    Examples:

        ctgplan report out/city/run.mcap --out out/city/report

        ctgplan report out/scip out/highs --out out/compare
    """
    from ..reports.commands.report import write_report  # heavy: not for --help

    run = run_context(ctx)
    with guarded(run):
        rep = write_report(list(logs), out, overwrite)
        for err in rep.errors:
            typer.echo(f"error: {err}", err=True)
        if rep.runs:
            run.echo(f"reported {len(rep.runs)} run(s): wrote {rep.index} and {len(rep.pngs)} PNG files")
        if rep.errors:
            raise typer.Exit(ExitCode.INPUT)
