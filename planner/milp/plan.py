"""A solved formulation read back as a typed plan."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .formulation import Formulation
from .solve import SolveResult, SolveStatus


@dataclass(frozen=True)
class Plan:
    """The outcome of one solve, whatever it was.

    ``states`` (H+1, n) and ``inputs`` (H, m) are None without a solution.
    ``arrival_steps`` has the first step at which each goal's TimeBin is 1
    (None when not reached in the horizon). ``terms`` splits the thesis's
    objective by variable block; ``objective`` is in the thesis's units.
    """

    formulation: str
    status: SolveStatus
    solver: str
    states: NDArray | None
    inputs: NDArray | None
    hover: NDArray | None
    arrival_steps: tuple[int | None, ...]
    objective: float
    terms: dict[str, float] = field(default_factory=dict)
    solve_time_s: float = 0.0
    build_time_s: float = 0.0
    n_vars: int = 0
    n_binaries: int = 0
    n_rows: int = 0
    message: str = ""
    hinted: bool = False
    x: NDArray | None = None
    iterations: int = 1

    @property
    def ok(self) -> bool:
        return self.status.has_solution

    @property
    def arrival_step(self) -> int | None:
        return self.arrival_steps[-1] if self.arrival_steps else None

    @property
    def first_command(self) -> NDArray | None:
        return None if self.inputs is None else self.inputs[0]


def _hover(f: Formulation, m, x: NDArray, states: NDArray) -> NDArray | None:
    """HovBin on every step: from the binaries where there are some, else from the speed."""
    if f.vehicle is None:
        return m.block(x, "HovBin") > 0.5 if "HovBin" in m.var_blocks else None
    from .formulation import hover_flags

    c = int(m.var_blocks["CirBin"][1][1]) if "CirBin" in m.var_blocks else 16
    flags = hover_flags(f.vehicle, states, c)
    if "HovBin" in m.var_blocks:
        hb = m.block(x, "HovBin") > 0.5
        if len(hb) == len(flags):
            return hb
        flags[np.array(f.moded_steps, dtype=int)] = hb
    return flags


def extract(f: Formulation, r: SolveResult, arrival_blocks: tuple[str, ...] | None = None) -> Plan:
    """Read states, inputs, modes, arrivals and objective terms from a solve result
    (every formulation's: a model without a vehicle has no states, inputs or modes).

    ``arrival_blocks`` default: every TimeBin block of the model, in order
    (``TimeBin`` for one goal, ``TimeBin1``, ``TimeBin2``, ... for several).
    """
    if arrival_blocks is None:
        arrival_blocks = tuple(n for n in f.model.var_blocks if n.startswith("TimeBin"))
    m = f.model
    common: dict[str, Any] = dict(formulation=f.name, status=r.status, solver=r.solver, solve_time_s=r.wall_time_s,
                  build_time_s=f.build_time_s, n_vars=m.n_vars, n_binaries=m.n_binaries,
                  n_rows=m.n_rows, message=r.message, hinted=r.hinted)
    if not r.status.has_solution or r.x is None:
        return Plan(states=None, inputs=None, hover=None, arrival_steps=(), objective=np.nan,
                    **common)
    x = r.x
    arrivals = []
    for name in arrival_blocks:
        tb = m.block(x, name) > 0.5
        arrivals.append(int(np.argmax(tb)) if tb.any() else None)
    terms = _terms(f, x)
    if "state" not in m.var_blocks:       # a model without a vehicle (the terrain fit)
        return Plan(states=None, inputs=None, hover=None, arrival_steps=tuple(arrivals),
                    objective=m.objective(x) / f.scale, terms=terms, x=x, **common)
    inputs = m.block(x, "input")
    states = m.block(x, "state")
    hover = _hover(f, m, x, states)
    if f.vehicle is not None and f.state0 is not None:
        # the solver's states carry big-M leakage (a binary at 1e-7 times M); the plan's
        # states are the model's own response to its inputs in the chosen (rounded) modes
        modes = hover if hover is not None else np.ones(len(states), bool)
        states = f.vehicle.simulate(f.state0, inputs, modes)
    return Plan(states=states, inputs=inputs, hover=hover,
                arrival_steps=tuple(arrivals), objective=m.objective(x) / f.scale, terms=terms,
                x=x, **common)


def _terms(f: Formulation, x: NDArray) -> dict[str, float]:
    """The thesis's objective split by variable block (and the constant offset)."""
    m, terms = f.model, {}
    for name, (start, shape) in m.var_blocks.items():
        size = int(np.prod(shape))
        if m.c[start:start + size].any():
            terms[name] = float(m.c[start:start + size] @ x[start:start + size]) / f.scale
    terms["offset"] = m.offset / f.scale
    return terms
