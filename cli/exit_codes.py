"""Every exit code of every command, in one table (the README's is checked against it).

Errors map to codes by their family in the one exception tree
(``missions/errors.py``); a flight's outcome maps to a code by its summary.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any

from ..missions.errors import (
    CtgplanError,
    InputError,
    InvalidMissionError,
    PlanningError,
    TerrainError,
)


class ExitCode(IntEnum):
    OK = 0                  # success; a flight completed cleanly
    INTERNAL = 1            # internal error (a bug: run with --debug and report it)
    INPUT = 2               # invalid input or output: a file, option, name; --out locked or full
    PLANNING = 3            # planning or terrain failure: window too large, goal blocked, no coverage
    REFUSED = 4             # refused by the checks before flight (validate; fly without --force)
    FLIGHT_FAILED = 5       # a flight aborted, timed out or trapped
    GATE = 6                # batch: a gate failed
    DEGRADED = 7            # a flight completed, with fallbacks, incursions or clearance breaches
    INTERRUPTED = 130       # Ctrl-C (128 + SIGINT)
    TERMINATED = 143        # SIGTERM (128 + SIGTERM)


# what each code means, as the docs' and the README's tables say it
MEANING = {
    ExitCode.OK: "success; a flight completed cleanly",
    ExitCode.INTERNAL: "internal error: a bug (run with `--debug` and report the traceback)",
    ExitCode.INPUT: "invalid input or output: a mission, option or waypoint name; an output that cannot be "
                    "written (a full disk, an `--out` that is a file, `--out` holding a run without "
                    "`--overwrite`, another ctgplan process writing the same `--out`)",
    ExitCode.PLANNING: "planning or terrain failure: CTG window too large, goal blocked or unreachable, terrain "
                       "not covering a point or unreadable",
    ExitCode.REFUSED: "refused by the checks before flight (`validate`; `fly` without `--force`)",
    ExitCode.FLIGHT_FAILED: "a flight aborted, timed out or trapped",
    ExitCode.GATE: "`batch`: a gate failed",
    ExitCode.DEGRADED: "a flight completed, but with fallbacks, incursions or a clearance breach deeper than "
                       "`simulation.clearance_tolerance_ft`",
    ExitCode.INTERRUPTED: "interrupted by Ctrl-C (SIGINT)",
    ExitCode.TERMINATED: "terminated by SIGTERM (128 + the signal's number, the shell's convention)",
}

# the families of the exception tree, most specific first
_ERRORS: tuple[tuple[type[CtgplanError], ExitCode], ...] = (
    (InputError, ExitCode.INPUT),
    (TerrainError, ExitCode.PLANNING),
    (PlanningError, ExitCode.PLANNING),
    (InvalidMissionError, ExitCode.REFUSED),
)


def for_error(exc: CtgplanError) -> ExitCode:
    """The exit code of an error of the tree."""
    return next((code for family, code in _ERRORS if isinstance(exc, family)), ExitCode.INTERNAL)


def for_signal(signum: int) -> int:
    """128 + the signal's number, the shell's convention."""
    return 128 + signum


def for_flight(summary: dict[str, Any]) -> ExitCode:
    """OK completed cleanly, DEGRADED with fallbacks, incursions or a clearance breach deeper
    than the tolerance, FLIGHT_FAILED aborted, timed out or trapped, INTERRUPTED interrupted."""
    if summary["outcome"] == "completed":
        degraded = summary["fallbacks"] or summary["incursions"] or summary.get("clearance_breaches")
        return ExitCode.DEGRADED if degraded else ExitCode.OK
    if summary["outcome"] == "interrupted":
        return ExitCode.INTERRUPTED
    return ExitCode.FLIGHT_FAILED
