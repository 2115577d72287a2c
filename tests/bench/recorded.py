"""The MILPs a real flight solves, recorded, and replayed under two solver settings (A/B).

Used by ``tests/bench/speed.py``: a lever on the solver is measured on the
models the closed loop builds (city block, Jacksboro), not on synthetic ones.
Replays are interleaved (A, B, A, B, ... per model) so that the machine's
noise falls on both alike.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path
from unittest import mock

import numpy as np

from ctgplan.planner.milp import plan as plan_module
from ctgplan.planner.milp.lp import MilpModel
from ctgplan.planner.milp.solve import SolveResult, SolverOptions, solve_model
from ctgplan.reports.commands.fly import FlyOptions, fly_mission


@dataclass(frozen=True)
class Recorded:
    formulation: str
    model: MilpModel
    hint: np.ndarray | None
    options: SolverOptions


def record(mission: Path, every: int = 1) -> list[Recorded]:
    """Fly ``mission`` and keep every ``every``-th model solved (with its hint and options)."""
    pending: list[tuple[MilpModel, np.ndarray | None, SolverOptions]] = []
    kept: list[Recorded] = []
    count = [0]

    def solving(model, options=SolverOptions(), hint=None):
        pending.append((model, hint, options))
        return solve_model(model, options, hint)

    real_extract = plan_module.extract

    def extracting(f, r, *a, **k):
        for model, hint, options in pending:
            if model is f.model:
                count[0] += 1
                if count[0] % every == 0:
                    kept.append(Recorded(f.name, model, hint, options))
        pending.clear()
        return real_extract(f, r, *a, **k)

    with ExitStack() as stack, tempfile.TemporaryDirectory() as tmp:
        for target in ("ctgplan.planner.milp.single_goal.solve_model",
                       "ctgplan.planner.task_solver.solve_model"):
            stack.enter_context(mock.patch(target, solving))
        for target in ("ctgplan.planner.milp.single_goal.extract",
                       "ctgplan.planner.task_solver.extract"):
            stack.enter_context(mock.patch(target, extracting))
        fly_mission(mission, Path(tmp), FlyOptions(overwrite=True))
    return kept


def ab(models: list[Recorded], a: Callable[[Recorded], MilpModel],
       b: Callable[[Recorded], MilpModel], repeat: int = 2,
       hints: tuple[bool, bool] = (True, True)) -> dict:
    """Solve every model under variant ``a`` and ``b`` (interleaved, ``repeat`` times each),
    with the recorded warm start or without (``hints``): per formulation, total and p95 of
    the per-model minimum, statuses, objective agreement."""
    out: dict = {}
    for kind in sorted({m.formulation for m in models}):
        group = [m for m in models if m.formulation == kind]
        times: dict[str, list[float]] = {"a": [], "b": []}
        statuses: dict[str, dict[str, int]] = {"a": {}, "b": {}}
        worst = 0.0
        for m in group:
            best = {"a": np.inf, "b": np.inf}
            results: dict[str, SolveResult] = {}
            for _ in range(repeat):
                for key, variant, hinted in (("a", a, hints[0]), ("b", b, hints[1])):
                    t0 = time.perf_counter()
                    r = solve_model(variant(m), m.options, m.hint if hinted else None)
                    best[key] = min(best[key], time.perf_counter() - t0)
                    results[key] = r
            for key in ("a", "b"):
                times[key].append(best[key])
                s = results[key].status.value
                statuses[key][s] = statuses[key].get(s, 0) + 1
            if results["a"].status.has_solution and results["b"].status.has_solution:
                oa, ob = results["a"].objective, results["b"].objective
                worst = max(worst, abs(oa - ob) / max(1.0, abs(oa)))
        out[kind] = {
            "models": len(group),
            **{f"{key}_total_s": float(sum(v)) for key, v in times.items()},
            **{f"{key}_p95_s": float(np.percentile(v, 95)) for key, v in times.items()},
            **{f"{key}_median_s": float(statistics.median(v)) for key, v in times.items()},
            "ratio_b_over_a": float(sum(times["b"]) / max(sum(times["a"]), 1e-12)),
            "statuses": statuses, "max_rel_objective_diff": worst}
    return out


def as_recorded(m: Recorded) -> MilpModel:
    return m.model


def without_scip_settings(m: Recorded) -> MilpModel:
    return replace(m.model, scip_settings=())


def with_heuristics(on: bool) -> Callable[[Recorded], MilpModel]:
    return lambda m: replace(m.model, primal_heuristics=on)
