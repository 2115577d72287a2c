"""The one exception tree of ctgplan.

Every error a user can cause derives from :class:`CtgplanError`; the CLI maps
each family to an exit code (``cli/exit_codes.py``) and prints its one-line
message (tracebacks only with ``--debug``). Errors also inherit the matching builtin where one fits, as
rasterio does (``TerrainFileError`` is an ``OSError``), so library callers can
catch what they already know.

It lives in ``missions/`` because that is the bottom of the dependency chain
(cli -> reports -> planner -> terrain -> missions): every layer can raise it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


class CtgplanError(Exception):
    """Base of every error ctgplan raises on purpose."""


@dataclass(frozen=True)
class Problem:
    """One problem found in an input file.

    ``where`` names the item and field (``waypoints[2] (E1).type``), ``line`` is
    the 1-based line in the file when known.
    """

    where: str
    message: str
    line: int | None = None

    def render(self, file: Path | str | None) -> str:
        prefix = ""
        if file is not None:
            prefix = f"{file}:{self.line}: " if self.line else f"{file}: "
        return f"{prefix}{self.where}: {self.message}" if self.where else f"{prefix}{self.message}"


class InputError(CtgplanError, ValueError):
    """A file or value given by the user is wrong (exit code 2)."""


class MissionError(InputError):
    """A mission (or parameter) file has one or more problems; all are listed."""

    def __init__(self, file: Path | str | None, problems: list[Problem]):
        self.file = file
        self.problems = list(problems)
        lines = [p.render(file) for p in self.problems]
        head = lines[0] if lines else f"{file}: invalid mission"
        more = f" (and {len(lines) - 1} more problem(s))" if len(lines) > 1 else ""
        super().__init__(head + more)

    def report(self) -> str:
        """Every problem, one per line."""
        return "\n".join(p.render(self.file) for p in self.problems)


class OutputError(InputError, OSError):
    """An output cannot be written where the user asked (exit 2): the path is named."""


class OutputLockedError(OutputError):
    """Another ctgplan process holds the output folder's lock (exit 2)."""


class TerrainError(CtgplanError):
    """Terrain data is missing, unreadable or does not cover a query (exit 3)."""


class TerrainFileError(TerrainError, OSError):
    """A terrain file cannot be opened or has an unusable layout."""


class TerrainCoverageError(TerrainError, ValueError):
    """A height was asked outside the terrain's coverage or on a void.

    Never answered with a silent 0 ft.
    """

    def __init__(self, message: str, count: int, first_point_ft: tuple[float, float]):
        self.count = count
        self.first_point_ft = first_point_ft
        super().__init__(message)


class PlanningError(CtgplanError):
    """The planner cannot do what was asked with the given inputs (exit 3)."""


class WindowTooLargeError(PlanningError, ValueError):
    """The CTG window of operation exceeds the allowed maximum (thesis §4.3.2)."""


class GoalBlockedError(PlanningError, ValueError):
    """The goal lies inside an obstacle or below the terrain."""


class GoalUnreachableError(PlanningError, ValueError):
    """No node of the decomposition can connect to the goal."""


class ModelError(PlanningError, ValueError):
    """A step's MILP cannot be built from its inputs (unbounded relaxed rows, bad terrain
    points): the closed loop counts the step as failed and falls back."""


class InvalidMissionError(CtgplanError):
    """The mission parses but fails the checks before flight (``ctgplan validate``)."""
