"""Distinct hover and cruise acceleration limits, solved exactly: a search over arrival steps.

When hover and cruise share (A, B) but not their horizontal acceleration
limits, the mode binaries (eqs. 2.7-2.9, 17 a step) matter only where a plan
is slow. The search (:func:`solve_by_arrival`) fixes the arrival step T of
eqs. 2.29-2.32 (TimeBin[T] = 1, the others 0; with ``stay`` TimeBin[t] = 1 from
T on; or no arrival in the horizon), in the order of the arrival term's cost
(T = 0, 1, ..., H, none), and solves each choice lazily:

1. a model with mode binaries at no step (the larger limit everywhere): a
   relaxation of the full model with this T;
2. where its plan is in hover with more than the hover limit, the steps (and
   their neighbours) get their binaries and the model is solved again, until
   the plan is feasible for the full model: then it is the optimum for this T.

A choice whose relaxation is infeasible, or whose relaxation costs at least the
best plan found so far, is dropped: every relaxation's optimum is a lower bound
of the full model's with the same T, so the best plan over all choices is the
full model's optimum (within the solver's gaps). With T fixed the arrival
binaries no longer blur the relaxation: the relaxed plan that arrives at step 8
cannot hide that with the hover limit no plan arrives before step 13.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..vehicle import VehicleModel
from .blocks import polygon_norm
from .formulation import Formulation, Settings, polygon_scale
from .plan import Plan, extract
from .solve import WALL_LIMITED, SolveResult, SolverOptions, SolveStatus, solve_model


def fix_arrival(f: Formulation, arrival: int | None, stay: bool) -> Formulation | None:
    """``f`` with its TimeBin fixed to arrive at step ``arrival`` (None: not in the horizon);
    None where the fast build already ruled that step out (TimeBin's upper bound 0)."""
    m = f.model
    tb = m.indices("TimeBin")
    want = np.zeros(len(tb))
    if arrival is not None:
        if stay:
            want[arrival:] = 1.0
        else:
            want[arrival] = 1.0
    if np.any(want > m.ub[tb]):
        return None
    lb, ub = m.lb.copy(), m.ub.copy()
    lb[tb] = ub[tb] = want
    return replace(f, model=replace(m, lb=lb, ub=ub))


def solve_by_arrival(p, s: Settings, options: SolverOptions, hint_inputs=None) -> Plan:
    """The full model's optimum (module docstring); ``p`` is a :class:`.single_goal.SingleGoal`."""
    from .single_goal import build_single_goal

    builds: dict[tuple[int, ...], Formulation] = {}
    best: tuple[float, Plan] | None = None
    solves, solve_s, build_s, relaxed = 0, 0.0, 0.0, None
    last: tuple[Formulation, SolveResult] | None = None

    def give_up(steps: tuple[int, ...], wall: bool = False) -> Plan:
        plan = best[1].inputs if best else relaxed
        if plan is None:      # out of budget before any plan: the relaxation, arrival free
            f = builds.get((), None) or build_single_goal(p, s, lazy_steps=())
            plan = extract(f, solve_model(f.model, options)).inputs
        ours = "the best plan so far" if best else "the last relaxed plan"
        out = _out_of_time(p, s, steps, [(ours, plan), ("the hint", hint_inputs)],
                           options.solver)
        why = WALL_LIMITED.format(limit=options.time_limit_s) if wall else \
            f"the search's budget of {options.search_solves} solves spent"
        return replace(out, solve_time_s=solve_s, build_time_s=build_s, iterations=solves,
                       message=f"{out.message}; {why}")

    for arrival in [*range(s.horizon + 1), None]:
        steps: tuple[int, ...] = ()
        while True:
            if steps not in builds:
                builds[steps] = build_single_goal(p, s, lazy_steps=steps)
                build_s += builds[steps].build_time_s
            f = fix_arrival(builds[steps], arrival, p.stay)
            if f is None:
                break
            budget = options.time_limit_s - solve_s - build_s
            if solves and (budget <= 0 or solves == options.search_solves):
                return give_up(steps, wall=budget <= 0)
            r = solve_model(f.model, replace(options, time_limit_s=max(budget, 0.05)))
            solves, solve_s, last = solves + 1, solve_s + r.wall_time_s, (f, r)
            if r.status == SolveStatus.INFEASIBLE:
                break
            if r.status != SolveStatus.OPTIMAL:       # a limit, or the solver failed
                return give_up(steps)
            if best is not None and r.objective >= best[0] - _tolerance(options, best[0]):
                break                                 # this arrival cannot do better
            plan = extract(f, r)
            relaxed = plan.inputs
            bad = hover_violations(p.vehicle, s, plan, steps)
            if not bad:
                best = (r.objective, plan)
                break
            # the steps next to a violation usually need their binaries next: add them too
            grow = {t + d for t in bad for d in (-1, 0, 1) if 0 < t + d <= s.horizon}
            steps = tuple(sorted(set(steps) | grow))
    # no arrival feasible (the last choice, none, is always tried): the model is infeasible
    assert last is not None
    plan = best[1] if best is not None else extract(*last)
    return replace(plan, solve_time_s=solve_s, build_time_s=build_s, iterations=solves)


def _tolerance(options: SolverOptions, objective: float) -> float:
    return max(options.absolute_gap, options.relative_gap * abs(objective))


def _out_of_time(p, s: Settings, steps: tuple[int, ...], candidates: list, solver: str) -> Plan:
    """The cheapest of the candidate input sequences, each priced in a model with binaries
    at ``steps`` (slacks included): a true feasible solution of the full problem.

    The candidates, (label, inputs) pairs, are the best (or the last relaxed) plan found
    so far and the caller's hint (in closed loop the previous plan shifted by one step,
    which respected the hover limit where a relaxed plan may not: pricing a relaxed plan
    alone once cost 1.5e7 against 1.3e6).
    """
    from .single_goal import build_single_goal, complete_single_goal

    f = build_single_goal(p, s, lazy_steps=steps)
    named = [(name, u) for name, u in candidates if u is not None]
    priced = [(f.model.objective(x), i, x) for i, x in enumerate(
        complete_single_goal(p, s, f, u) for _, u in named)]
    if not priced:
        return extract(f, SolveResult(SolveStatus.NO_SOLUTION, None, np.nan, 0.0, solver,
                                      "budget spent in the arrival search before any plan"))
    objective, i, x = min(priced, key=lambda t: t[:2])
    which = named[i][0]
    return extract(f, SolveResult(SolveStatus.FEASIBLE, x, objective, 0.0, solver,
                                  f"budget spent in the arrival search: {which}, priced"))


def hover_violations(veh: VehicleModel, s: Settings, plan: Plan, steps) -> list[int]:
    """Steps without binaries where the plan is in hover but uses more than its limit."""
    if plan.states is None:
        return []
    x, ax, c = plan.states, veh.axes, s.polygon_sides
    speed = polygon_norm(x[:, ax], x[:, ax + 1], c)
    accel = polygon_norm(x[:, 2 * ax], x[:, 2 * ax + 1], c)
    slow = speed < veh.vlim_fps - 1e-6
    over = accel > polygon_scale(veh, s) * veh.hover.max_accel_h_fps2 + 1e-6
    return [t for t in np.flatnonzero(slow & over).tolist() if t != 0 and t not in steps]
