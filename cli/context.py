"""Run state shared by the commands (kept in typer's context, never in globals)."""

from __future__ import annotations

import errno
import logging
import signal
import sys
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import click
import typer

from ..missions.errors import CtgplanError, MissionError
from .exit_codes import ExitCode, for_error, for_signal

# errors of the environment, not of ctgplan: a full disk, a folder one may not write
_ENV_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOTDIR,
               errno.EISDIR, errno.EEXIST, errno.ENOENT, errno.EFBIG, errno.ENAMETOOLONG}


class Terminated(KeyboardInterrupt):
    """A termination signal (SIGTERM), handled like Ctrl-C but exiting 128 + its number."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@dataclass(frozen=True)
class RunContext:
    verbosity: int = 0      # -1 quiet, 0 normal, 1+ verbose
    debug: bool = False

    def echo(self, message: str) -> None:
        """Normal output (stdout), silenced by -q."""
        if self.verbosity >= 0:
            typer.echo(message)


def run_context(ctx: typer.Context) -> RunContext:
    return ctx.obj if isinstance(ctx.obj, RunContext) else RunContext()


def configure_logging(verbosity: int) -> None:
    """ctgplan's warnings by default; -v its decisions (INFO: one line per step, event,
    transition and map), -vv every solve (DEBUG); the libraries' own logs only from -vvv.

    Libraries log their own diagnostics at INFO (rasterio: "GDAL signalled an
    error" next to the one-line message ctgplan already gives for the same file).
    """
    own = logging.WARNING if verbosity <= 0 else logging.INFO if verbosity == 1 else logging.DEBUG
    logging.basicConfig(level=logging.DEBUG if verbosity >= 3 else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr, force=True)
    logging.getLogger("ctgplan").setLevel(own)


@contextmanager
def guarded(run: RunContext) -> Iterator[None]:
    """Map ctgplan errors to one-line messages and exit codes (tracebacks with --debug)."""
    try:
        yield
    except MissionError as exc:
        _fail(run, exc.report(), for_error(exc))
    except CtgplanError as exc:
        _fail(run, f"error: {exc}", for_error(exc))
    except Terminated as exc:
        _fail(run, f"terminated by {signal.Signals(exc.signum).name}", for_signal(exc.signum))
    except KeyboardInterrupt:
        _fail(run, "interrupted", ExitCode.INTERRUPTED)
    except OSError as exc:
        if exc.errno not in _ENV_ERRNOS:
            _internal(run, exc)
        where = f"{exc.filename}: " if exc.filename else ""
        _fail(run, f"error: {where}{exc.strerror or exc}", ExitCode.INPUT)
    except (typer.Exit, typer.Abort, click.ClickException):
        raise
    except Exception as exc:  # noqa: BLE001 - the last line of defence of a CLI
        _internal(run, exc)


def _internal(run: RunContext, exc: BaseException) -> None:
    _fail(run, f"internal error: {type(exc).__name__}: {exc} (run with --debug for the "
               "traceback and report it)", ExitCode.INTERNAL)


def _fail(run: RunContext, message: str, code: int) -> None:
    if run.debug:
        traceback.print_exc(file=sys.stderr)
    typer.echo(message, err=True)
    raise typer.Exit(code)
