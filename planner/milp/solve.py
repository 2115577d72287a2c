"""Solve a :class:`MilpModel` with an OR-Tools backend; every outcome is a typed result.

Backends: SCIP (default), HiGHS and CP-SAT through OR-Tools' model builder,
CBC through pywraplp (loaded from the model's proto). The solver status is
checked explicitly and mapped to :class:`SolveStatus`; no exception escapes
:func:`solve_model` (a crash of the backend's Python layer is ``ABNORMAL``).

Reproducibility: one thread, a fixed seed, explicit gaps, and a node limit
(a deterministic work limit) in addition to the wall-clock safety limit, so
the same model gives the same solution on any machine unless the wall-clock
limit is hit (reported as such).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ...missions.params import MilpParams, Solver
from .lp import MilpModel
from .scip_tuning import PRESOLVE_MIN_BINARIES, RESCUE_SCALING, SCIP_HEURISTICS

SOLVERS = tuple(str(v) for v in Solver)


class SolveStatus(StrEnum):
    OPTIMAL = "optimal"
    FEASIBLE = "feasible"          # a limit was hit with an incumbent
    INFEASIBLE = "infeasible"
    NO_SOLUTION = "no_solution"    # a limit was hit before any incumbent
    ABNORMAL = "abnormal"          # invalid model, solver error, unbounded, unavailable

    @property
    def has_solution(self) -> bool:
        return self in (SolveStatus.OPTIMAL, SolveStatus.FEASIBLE)


_MILP = MilpParams()      # the defaults, defined once in missions/params.py


@dataclass(frozen=True)
class SolverOptions:
    solver: str = str(_MILP.solver)
    time_limit_s: float = _MILP.time_limit_s
    node_limit: int = _MILP.node_limit
    relative_gap: float = _MILP.relative_gap
    absolute_gap: float = _MILP.absolute_gap
    threads: int = _MILP.threads
    seed: int = 0
    search_solves: int = _MILP.search_solves     # the arrival search's budget of solves (0: none)

    @classmethod
    def from_params(cls, milp: MilpParams, seed: int = 0) -> SolverOptions:
        """The options of a parameter set's ``milp`` section."""
        return cls(str(milp.solver), milp.time_limit_s, milp.node_limit, milp.relative_gap,
                   milp.absolute_gap, milp.threads, seed, milp.search_solves)


@dataclass(frozen=True)
class SolveResult:
    status: SolveStatus
    x: NDArray | None
    objective: float
    wall_time_s: float
    solver: str
    message: str = ""
    hinted: bool = False


def _specific_parameters(o: SolverOptions, presolve: bool = True, heuristics: bool = True) -> str:
    if o.solver == "scip":
        return "\n".join([f"limits/gap = {o.relative_gap!r}", f"limits/absgap = {o.absolute_gap!r}",
                          f"limits/nodes = {o.node_limit}", f"randomization/randomseedshift = {o.seed}",
                          f"parallel/maxnthreads = {o.threads}",
                          # cutting planes pay off at the root only on these small models:
                          # measured 2x faster with mode binaries, no slower without
                          "separating/maxrounds = 0", "separating/maxroundsroot = 5",
                          # Ctrl-C belongs to ctgplan (finish the log, exit 130): SCIP would
                          # swallow it and just end the solve in progress
                          "misc/catchctrlc = FALSE"]
                         + ([] if presolve else ["presolving/maxrounds = 0"])
                         + ([] if heuristics else [f"heuristics/{n}/freq = -1" for n in SCIP_HEURISTICS]))
    if o.solver == "highs":
        # HiGHS 1.12 ends most single-goal solves in "Solve error": its check after the
        # MIP finds 1.00001e-6 of infeasibility against the default 1e-6 tolerance (27 of
        # the 30 single-goal benchmark models); at 1e-5 all 30 solve, with SCIP's optima
        return "\n".join([f"mip_rel_gap={o.relative_gap!r}", f"mip_abs_gap={o.absolute_gap!r}",
                          "mip_feasibility_tolerance=1e-05",
                          f"mip_max_nodes={o.node_limit}", f"threads={o.threads}",
                          f"random_seed={o.seed}", "output_flag=false", "log_to_console=false"])
    if o.solver == "cp-sat":
        return (f"num_workers:{o.threads} relative_gap_limit:{o.relative_gap!r} "
                f"absolute_gap_limit:{o.absolute_gap!r} random_seed:{o.seed} "
                f"max_deterministic_time:{max(1.0, o.node_limit / 1000.0)!r}")
    return ""


def solve_model(model: MilpModel, options: SolverOptions = SolverOptions(),
                hint: NDArray | None = None) -> SolveResult:
    """Solve ``model``; ``hint`` is a full assignment offered as a starting solution."""
    t0 = time.perf_counter()
    try:
        if options.solver not in SOLVERS:
            return SolveResult(SolveStatus.ABNORMAL, None, np.nan, 0.0, options.solver,
                               f"unknown solver {options.solver!r}; expected one of "
                               f"{', '.join(SOLVERS)}")
        if options.solver == "cbc":
            status, x, obj, msg, hinted = _solve_cbc(model, options)
        else:
            status, x, obj, msg, hinted = _solve_with_retries(model, options, hint, t0)
    except Exception as exc:  # noqa: BLE001 - a solver failure must never crash a run
        status, x, obj, msg, hinted = (SolveStatus.ABNORMAL, None, np.nan,
                                       f"{type(exc).__name__}: {exc}", False)
    wall = time.perf_counter() - t0
    if status in (SolveStatus.FEASIBLE, SolveStatus.NO_SOLUTION) and \
            wall >= WALL_LIMITED_SHARE * options.time_limit_s:
        msg = (f"{msg}; " if msg else "") + WALL_LIMITED.format(limit=options.time_limit_s)
    return SolveResult(status, x, obj, wall, options.solver, msg, hinted)


# A solve that ends without proving its plan after this share of its wall-clock limit was
# stopped by the clock, not by its node limit: its plan depends on the machine's speed.
WALL_LIMITED_SHARE = 0.95
WALL_LIMITED = ("stopped at the wall-clock limit ({limit:g} s), not the node limit: the plan depends on "
                "this machine's speed")


def wall_limited(message: str) -> bool:
    """Whether a solve's message says the wall-clock limit stopped it."""
    return "stopped at the wall-clock limit" in (message or "")


_FAILED = (SolveStatus.NO_SOLUTION, SolveStatus.ABNORMAL)


def _solve_with_retries(model: MilpModel, o: SolverOptions, hint: NDArray | None, t0: float):
    """The model builder's solve, again where SCIP stopped early without a plan.

    SCIP can stop on "unresolved numerical troubles" in an LP: along the path a hint
    sends it down (seen in closed loop; the same model solves cold), and on a
    two-waypoint model cold, dropping the incumbent it had (its aggressive LP
    scaling, :data:`RESCUE_SCALING`, solves it). Out of time is not retried.
    """
    status, x, obj, msg, hinted = _solve_model_builder(model, o, hint)

    def left() -> SolverOptions:
        return replace(o, time_limit_s=max(o.time_limit_s - (time.perf_counter() - t0), 0.05))

    if hinted and status in _FAILED:
        status, x, obj, msg2, hinted = _solve_model_builder(model, left(), None)
        msg = f"hinted solve failed ({status_name(msg) or 'no solution'}); solved again " \
              f"without the hint" + (f": {msg2}" if msg2 else "")
    if (o.solver == "scip" and status == SolveStatus.NO_SOLUTION
            and time.perf_counter() - t0 < 0.9 * o.time_limit_s):
        rescue = replace(model, scip_settings=(*model.scip_settings, RESCUE_SCALING))
        status, x, obj, msg2, hinted = _solve_model_builder(rescue, left(), None)
        msg = f"SCIP stopped early without a plan ({status_name(msg) or 'numerical trouble'}); " \
              f"solved again with {RESCUE_SCALING!r}" + (f": {msg2}" if msg2 else "")
    return status, x, obj, msg, hinted


def status_name(message: str) -> str:
    return message.split(":")[0] if message else ""


def _helper(model: MilpModel):
    """The model in OR-Tools' C++ model-builder helper, straight from the sparse arrays.

    The helper is used without ``model_builder.py`` on top: that module imports
    pandas (0.6 s at start-up) and returns solutions as pandas Series.
    """
    from ortools.linear_solver.python import model_builder_helper as mbh

    h = mbh.ModelBuilderHelper()
    bounds = (model.lb, model.ub, model.c, model.row_lo, model.row_hi)
    h.fill_model_from_sparse_data(*bounds, sp.csr_matrix(model.a))  # type: ignore[arg-type]
    for j in np.flatnonzero(model.is_int):
        h.set_var_integrality(int(j), True)
    h.set_objective_offset(model.offset)
    return h


@contextmanager
def _native_output_silenced() -> Iterator[None]:
    """The solver's C-level stdout and stderr go to /dev/null during a solve.

    SCIP prints some warnings past every verbosity setting straight to the C
    streams ("EMAISM: numerical violation after disaggregating variable", on
    models with large weights): they would land between ctgplan's own lines and,
    with ``fly --json``, in the JSON. The statuses say what matters.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def _solve_model_builder(model: MilpModel, o: SolverOptions, hint: NDArray | None):
    from ortools.linear_solver.python import model_builder_helper as mbh

    h = _helper(model)
    solver = mbh.ModelSolverHelper("sat" if o.solver == "cp-sat" else o.solver)
    if not solver.solver_is_supported():
        return SolveStatus.ABNORMAL, None, np.nan, f"{o.solver} is not available", False
    solver.set_time_limit_in_seconds(o.time_limit_s)
    solver.set_solver_specific_parameters(
        _specific_parameters(o, presolve=model.n_binaries >= PRESOLVE_MIN_BINARIES,
                             heuristics=model.primal_heuristics)
        + ("".join(f"\n{line}" for line in model.scip_settings) if o.solver == "scip" else ""))
    # HiGHS crashes (segfault) on hints through OR-Tools 9.15's model builder: never give it one
    hinted = hint is not None and o.solver != "highs"
    if hinted:
        for j, value in enumerate(np.asarray(hint, float)):
            h.add_hint(j, float(value))
    with _native_output_silenced():
        solver.solve(h)
    st = solver.status()
    status = {mbh.SolveStatus.OPTIMAL: SolveStatus.OPTIMAL,
              mbh.SolveStatus.FEASIBLE: SolveStatus.FEASIBLE,
              mbh.SolveStatus.INFEASIBLE: SolveStatus.INFEASIBLE,
              mbh.SolveStatus.NOT_SOLVED: SolveStatus.NO_SOLUTION,
              mbh.SolveStatus.UNKNOWN_STATUS: SolveStatus.NO_SOLUTION}.get(st, SolveStatus.ABNORMAL)
    msg = "" if status != SolveStatus.ABNORMAL else f"{st.name}: {solver.status_string()}"
    if o.solver == "cp-sat" and st == mbh.SolveStatus.MODEL_INVALID and not model.is_int.all():
        msg = ("MODEL_INVALID: CP-SAT takes integer variables only and this model has "
               f"{int((~model.is_int).sum())} continuous ones; use scip, highs or cbc")
    if status.has_solution:
        x = np.asarray(solver.variable_values(), float).ravel()
        return status, x, float(solver.objective_value()), msg, hinted
    return status, None, np.nan, msg, hinted


def _solve_cbc(model: MilpModel, o: SolverOptions):
    from ortools.linear_solver import pywraplp  # type: ignore[attr-defined]
    from ortools.linear_solver.python import model_builder_helper as mbh

    proto = mbh.to_mpmodel_proto(_helper(model))
    solver = pywraplp.Solver.CreateSolver("CBC")
    if solver is None:
        return SolveStatus.ABNORMAL, None, np.nan, "cbc is not available", False
    error = solver.LoadModelFromProto(proto)
    if error:
        return SolveStatus.ABNORMAL, None, np.nan, f"cbc rejected the model: {error}", False
    solver.SetTimeLimit(int(o.time_limit_s * 1000))
    solver.SetNumThreads(o.threads)
    params = pywraplp.MPSolverParameters()
    params.SetDoubleParam(params.RELATIVE_MIP_GAP, o.relative_gap)
    st = solver.Solve(params)
    status = {pywraplp.Solver.OPTIMAL: SolveStatus.OPTIMAL,
              pywraplp.Solver.FEASIBLE: SolveStatus.FEASIBLE,
              pywraplp.Solver.INFEASIBLE: SolveStatus.INFEASIBLE,
              pywraplp.Solver.NOT_SOLVED: SolveStatus.NO_SOLUTION}.get(st, SolveStatus.ABNORMAL)
    if status.has_solution:
        x = np.array([v.solution_value() for v in solver.variables()])
        return status, x, float(solver.Objective().Value()), "", False
    return status, None, np.nan, "" if status != SolveStatus.ABNORMAL else f"cbc status {st}", False
