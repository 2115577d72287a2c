"""The ``ctgplan`` command line: thin commands over the package's entry points.

Exit codes: one table for every command, ``cli/exit_codes.py``. The command
modules import the heavy layers (terrain, planner, reports) inside their
functions, so ``ctgplan --help`` loads only typer and the shared names.
"""

from __future__ import annotations

import typer

from . import (
    batch,
    ctg_map,
    export,
    fly,
    import_osm,
    import_plan,
    layout,
    report,
    schema,
    sysid,
    validate,
)
from .context import RunContext, configure_logging

app = typer.Typer(
    name="ctgplan",
    help="Batch mission planner and analysis tool for autonomous helicopters "
         "(MILP receding-horizon planning on global cost-to-go maps, Toupet 2006).\n\n"
         "Examples:\n\n"
         "  ctgplan fly missions/examples/city_block.yaml --out out/city\n\n"
         "  ctgplan ctg-map missions/examples/city_block.yaml --out out/ctg",
    no_args_is_help=True,
    add_completion=True,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # only for --version
    try:
        return version("ctgplan")
    except PackageNotFoundError:
        return "unknown"


def _version(value: bool) -> None:
    if value:
        typer.echo(f"ctgplan {package_version()}")
        raise typer.Exit()


@app.callback()
def main_options(
    ctx: typer.Context,
    verbose: int = typer.Option(
        0, "--verbose", "-v", count=True,
        help="Log the decisions: -v every step, event and map; -vv every solve; -vvv the libraries too."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only errors."),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks of errors."),
    show_version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                      help="Print the version and exit."),
) -> None:
    verbosity = -1 if quiet else verbose
    configure_logging(verbosity)
    ctx.obj = RunContext(verbosity=verbosity, debug=debug)


app.command("fly")(fly.fly)
app.command("ctg-map")(ctg_map.ctg_map)
app.command("report")(report.report)
app.command("validate")(validate.validate)
app.command("batch")(batch.batch)
app.command("import-plan")(import_plan.import_plan)
app.command("import-osm")(import_osm.import_osm)
app.command("export")(export.export)
app.command("layout")(layout.layout)
app.command("schema")(schema.schema)
app.add_typer(sysid.app, name="sysid")


def main() -> None:
    app()
