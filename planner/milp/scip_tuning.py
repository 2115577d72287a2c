"""SCIP's tuning, in one place: which formulations run without primal heuristics, with
which further parameters, when presolve runs, and the retry's LP scaling.

Every setting here was measured on the models flights record (``tests/bench/recorded.py``,
interleaved A/B, every solve optimal both ways); the numbers below are the ratios of solve
time with the setting to without.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .formulation import Settings


# Presolve costs more than it saves on models with few binaries whose bounds the fast
# build already tightened (a closed-loop city block spends about half the SCIP time without
# it, 16 arrival binaries a solve, the same objectives to 1e-6). With mode binaries
# (hundreds) presolve pays off: without it distinct-mode solves run into their budget.
PRESOLVE_MIN_BINARIES = 48


# The LP scaling SCIP's retry uses after it stopped early without a plan (see solve_model).
RESCUE_SCALING = "lp/scaling = 2"


# SCIP 9's primal heuristics (every plug-in of the default build; an unknown name would make
# the solve INVALID_SOLVER_PARAMETERS, so tests/planner catch a renamed one). Formulations whose
# models the LP and branching solve fast switch them off (MilpModel.primal_heuristics).
SCIP_HEURISTICS = (
    "actconsdiving adaptivediving alns bound clique coefdiving completesol conflictdiving "
    "crossover dins distributiondiving dps dualval farkasdiving feaspump fixandinfer fracdiving "
    "gins guideddiving indicator indicatordiving intdiving intshifting linesearchdiving "
    "localbranching locks lpface mpec multistart mutation nlpdiving objpscostdiving octane ofins "
    "oneopt padm proximity pscostdiving randrounding rens reoptsols repair rins rootsoldiving "
    "rounding scheduler shiftandpropagate shifting simplerounding subnlp trivial "
    "trivialnegation trustregion trysol twoopt undercover vbounds veclendiving zeroobj "
    "zirounding").split()


# Formulations whose models SCIP solves faster with its primal heuristics off (the LP and
# branching find the optimum; the heuristics' sub-MIPs cost more than they save), measured on
# the models a flight records (tests/bench/speed.py, interleaved, every solve optimal both ways):
# single goal 0.80x the solve time (city block and Jacksboro), terrain fit 0.67x. Contour
# models are slower without them (kept on). As-written builds keep them: with the thesis's
# K = 10,000 a binary at SCIP's integrality tolerance (1e-6) frees a slope change of 0.01, and
# the heuristics' solutions were what kept such fits honest (tests/planner/test_fast_exact.py).
PRIMAL_HEURISTICS = {"single_goal": False, "terrain_fit": False}


# The terrain fit (36 variables, 11 binaries) solves in 0.62x the time without root cuts,
# root propagation and conflict analysis (same recorded models, every solve optimal); the
# single goal gains 3-6 % at most from the same (within the noise: not taken), and its
# mode binaries need the root cuts (2x faster with them).
# The fast contour build (the incremental reference, contour.py) without presolve: 0.91x
# on Jacksboro's recorded contour problems.
SCIP_SETTINGS = {"terrain_fit": ("separating/maxroundsroot = 0", "propagating/maxroundsroot = 0",
                                 "conflict/enable = FALSE"),
                 "contour": ("presolving/maxrounds = 0",)}


def primal_heuristics(name: str, s: Settings) -> bool:
    """Whether SCIP's primal heuristics run on ``name``'s models."""
    return PRIMAL_HEURISTICS.get(name, True) or not s.fast


def scip_settings(name: str, s: Settings) -> tuple[str, ...]:
    """Further SCIP parameter lines for ``name``'s models."""
    return SCIP_SETTINGS.get(name, ()) if s.fast else ()
