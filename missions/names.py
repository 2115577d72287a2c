"""The names every layer and the command line share, in a module that imports nothing heavy.

The CLI derives its choices from these enums (``--solver``, ``--environment``)
without importing the schema, the geodesy or the solvers, so ``ctgplan --help``
starts fast.
"""

from __future__ import annotations

from enum import IntEnum, StrEnum


class Solver(StrEnum):
    """The MILP backends of OR-Tools ctgplan can use (the one list: params, core and CLI)."""

    SCIP = "scip"
    HIGHS = "highs"
    CBC = "cbc"
    CP_SAT = "cp-sat"


class Planner(StrEnum):
    """What flies the urban legs: the thesis's CTG planner or an alternative it rejects."""

    CTG = "ctg"
    OBSTACLE_MILP = "obstacle-milp"
    VISIBILITY = "visibility"


class Limits(StrEnum):
    """How the MILP treats the vehicle's limits: ``physical`` (hard accelerations, polygons
    inside the circles, speed bounds braking can follow) or as the ``thesis`` writes them."""

    PHYSICAL = "physical"
    THESIS = "thesis"


class LocalGoalRule(StrEnum):
    """How CTG legs choose the MILP's goal: the route point in ``sight``, the thesis's free
    ``disc``, or ``auto`` (sight while the model predicts the truth)."""

    SIGHT = "sight"
    DISC = "disc"
    AUTO = "auto"


class SightCorridor(StrEnum):
    """Where the sight rule keeps the plan: the line's free ``region``, a band round the
    ``line``, or nowhere (``off``)."""

    REGION = "region"
    LINE = "line"
    OFF = "off"


class SightTurn(StrEnum):
    """What the sight rule does where the route turns out of sight: aim ``through`` the
    corner, or ``stop`` before it."""

    THROUGH = "through"
    STOP = "stop"


class WaypointType(IntEnum):
    """Waypoint types 0-7 of thesis §4.3.1."""

    SIMPLE_HOVER = 0
    URBAN_HOVER = 1
    TERRAIN_HOVER = 2
    SIMPLE_TRANSITION = 3
    CONTOUR_HOVER = 4
    CONTOUR_TRANSITION = 5
    URBAN_TRANSITION = 6
    TERRAIN_TRANSITION = 7

    @property
    def hover(self) -> bool:
        """True when the vehicle plans to stop at the waypoint."""
        return self in (0, 1, 2, 4)

    @property
    def environment(self) -> str:
        """'simple' (obstacles ignored), 'urban', 'terrain' or 'contour'."""
        return {0: "simple", 3: "simple", 1: "urban", 6: "urban",
                2: "terrain", 7: "terrain", 4: "contour", 5: "contour"}[int(self)]

    @property
    def uses_ctg(self) -> bool:
        """Urban and terrain waypoints are reached through a cost-to-go map."""
        return self.environment in CTG_ENVIRONMENTS

    @property
    def label(self) -> str:
        """``urban/hover``: the environment and whether the vehicle stops there."""
        return f"{self.environment}/{'hover' if self.hover else 'transition'}"


CTG_ENVIRONMENTS = ("urban", "terrain")     # the environments flown on a CTG map
