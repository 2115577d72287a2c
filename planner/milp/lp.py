"""A linear model built from coefficient arrays (no expression objects).

Variables are declared in named blocks of any shape and come back as integer
index arrays of that shape; constraints are added a block at a time as
``lo <= sum_k coefs[r, k] * x[cols[r, k]] <= hi`` with (R, K) arrays, so a
whole family of thesis constraints (``dyn-hover-upper[t, s]`` for every t and
s) is one numpy call. A row block names the thesis equation it implements
(``eq="2.12"``), so a violated row reads ``vmax-z-upper[3] (eq. 2.12)``.
``freeze`` returns the immutable :class:`MilpModel` (a CSR matrix and bounds)
that every solver backend reads.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

INF = np.inf


@dataclass(frozen=True)
class MilpModel:
    """An immutable MILP: min c.x + offset, row_lo <= A x <= row_hi, lb <= x <= ub."""

    a: sp.csr_array
    row_lo: NDArray
    row_hi: NDArray
    lb: NDArray
    ub: NDArray
    is_int: NDArray
    c: NDArray
    offset: float
    var_blocks: Mapping[str, tuple[int, tuple[int, ...]]]
    row_blocks: Mapping[str, tuple[int, int]]
    row_eqs: Mapping[str, str] = field(default_factory=dict)   # row block -> thesis equation
    # whether the solver's primal heuristics run (SCIP); off where measured to cost more
    # than they find (tests/bench/speed.py)
    primal_heuristics: bool = True
    # further SCIP parameter lines ("name = value") the formulation measured to pay
    scip_settings: tuple[str, ...] = ()

    @property
    def n_vars(self) -> int:
        return len(self.lb)

    @property
    def n_rows(self) -> int:
        return len(self.row_lo)

    @property
    def n_binaries(self) -> int:
        return int(self.is_int.sum())

    def block(self, x: NDArray, name: str) -> NDArray:
        """The values of variable block ``name`` in a solution vector, in its shape."""
        start, shape = self.var_blocks[name]
        return x[start:start + int(np.prod(shape))].reshape(shape)

    def indices(self, name: str) -> NDArray:
        start, shape = self.var_blocks[name]
        return np.arange(start, start + int(np.prod(shape))).reshape(shape)

    def var_name(self, j: int) -> str:
        for name, (start, shape) in self.var_blocks.items():
            size = int(np.prod(shape))
            if start <= j < start + size:
                idx = np.unravel_index(j - start, shape) if shape else ()
                return f"{name}[{','.join(map(str, idx))}]" if shape else name
        raise IndexError(j)

    def row_name(self, i: int) -> str:
        """``block[k]``, with the thesis equation when the block names one: ``(eq. 2.12)``."""
        for name, (start, count) in self.row_blocks.items():
            if start <= i < start + count:
                eq = self.row_eqs.get(name)
                return f"{name}[{i - start}]" + (f" (eq. {eq})" if eq else "")
        raise IndexError(i)

    def violations(self, x: NDArray, tol: float = 1e-6) -> list[str]:
        """Names of the rows and bounds ``x`` violates by more than ``tol``."""
        ax = self.a @ x
        bad = [self.row_name(int(i)) for i in np.flatnonzero((ax < self.row_lo - tol)
                                                             | (ax > self.row_hi + tol))]
        bad += [self.var_name(int(j)) for j in np.flatnonzero((x < self.lb - tol) | (x > self.ub + tol))]
        frac = np.abs(x - np.round(x)) > tol
        bad += [self.var_name(int(j)) + " (not integral)" for j in np.flatnonzero(self.is_int & frac)]
        return bad

    def objective(self, x: NDArray) -> float:
        return float(self.c @ x + self.offset)


@dataclass
class ModelBuilder:
    """Collects variable blocks, row blocks and objective terms as arrays."""

    _lb: list = field(default_factory=list)
    _ub: list = field(default_factory=list)
    _int: list = field(default_factory=list)
    _vars: dict = field(default_factory=dict)
    _n: int = 0
    _rows: list = field(default_factory=list)
    _row_blocks: dict = field(default_factory=dict)
    _row_eqs: dict = field(default_factory=dict)
    _m: int = 0
    _obj_cols: list = field(default_factory=list)
    _obj_coefs: list = field(default_factory=list)
    offset: float = 0.0

    def var(self, name: str, shape: tuple[int, ...] | int, lb: ArrayLike = -INF,
            ub: ArrayLike = INF, integer: bool = False) -> NDArray:
        """A block of variables; returns their indices with ``shape``."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if name in self._vars:
            raise ValueError(f"variable block {name} declared twice")
        size = int(np.prod(shape))
        self._lb.append(np.broadcast_to(np.asarray(lb, float), shape).ravel())
        self._ub.append(np.broadcast_to(np.asarray(ub, float), shape).ravel())
        self._int.append(np.full(size, integer))
        self._vars[name] = (self._n, shape)
        idx = np.arange(self._n, self._n + size).reshape(shape)
        self._n += size
        return idx

    def bounds(self) -> tuple[NDArray, NDArray]:
        """(lb, ub) of every variable declared so far."""
        if not self._lb:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(self._lb), np.concatenate(self._ub)

    def tighten_upper(self, idx: NDArray, ub: ArrayLike) -> None:
        """Lower the upper bounds of variables ``idx`` (a presolve that holds the optimum)."""
        flat = np.asarray(idx).ravel()
        new = np.broadcast_to(np.asarray(ub, float), np.shape(idx)).ravel()
        starts = np.array([start for start, _ in self._vars.values()])
        owner = np.searchsorted(starts, flat, side="right") - 1    # blocks are contiguous
        for k in np.unique(owner):
            sel = owner == k
            arr = self._ub[k].copy()
            local = flat[sel] - starts[k]
            arr[local] = np.minimum(arr[local], new[sel])
            self._ub[k] = arr

    def binary(self, name: str, shape: tuple[int, ...] | int) -> NDArray:
        return self.var(name, shape, 0.0, 1.0, integer=True)

    def rows(self, name: str, cols: ArrayLike, coefs: ArrayLike, lo: ArrayLike = -INF,
             hi: ArrayLike = INF, eq: str | None = None) -> None:
        """Rows ``lo <= sum_k coefs[r, k] x[cols[r, k]] <= hi``; arrays broadcast to (R, K).

        ``eq``: the thesis equation the block implements (for messages and the docs).
        """
        if eq is not None:
            self._row_eqs[name] = eq
        cols, coefs = np.broadcast_arrays(np.atleast_2d(cols), np.atleast_2d(coefs))
        r = cols.shape[0]
        lo = np.broadcast_to(np.asarray(lo, float), (r,))
        hi = np.broadcast_to(np.asarray(hi, float), (r,))
        if name in self._row_blocks:
            start, count = self._row_blocks[name]
            if start + count != self._m:
                raise ValueError(f"row block {name} must be added in one piece")
            self._row_blocks[name] = (start, count + r)
        else:
            self._row_blocks[name] = (self._m, r)
        self._rows.append((cols.astype(np.int64), coefs.astype(float), lo.copy(), hi.copy()))
        self._m += r

    def minimize(self, cols: ArrayLike, coefs: ArrayLike) -> None:
        """Add ``sum coefs * x[cols]`` to the objective."""
        cols, coefs = np.broadcast_arrays(np.asarray(cols), np.asarray(coefs, float))
        self._obj_cols.append(cols.ravel())
        self._obj_coefs.append(coefs.ravel())

    def freeze(self, primal_heuristics: bool = True, scip_settings: tuple[str, ...] = ()
               ) -> MilpModel:
        n = self._n
        rows, cols, vals, lo, hi = [], [], [], [], []
        start = 0
        for c, k, row_lo, row_hi in self._rows:
            r = c.shape[0]
            rows.append(np.repeat(np.arange(start, start + r), c.shape[1]))
            cols.append(c.ravel())
            vals.append(k.ravel())
            lo.append(row_lo)
            hi.append(row_hi)
            start += r
        if rows:
            r_all, c_all, v_all = map(np.concatenate, (rows, cols, vals))
            keep = v_all != 0.0
            a = sp.csr_array((v_all[keep], (r_all[keep], c_all[keep])), shape=(start, n))
            a.sum_duplicates()
            row_lo, row_hi = np.concatenate(lo), np.concatenate(hi)
        else:
            a = sp.csr_array((0, n))
            row_lo = row_hi = np.zeros(0)
        c = np.zeros(n)
        if self._obj_cols:
            np.add.at(c, np.concatenate(self._obj_cols), np.concatenate(self._obj_coefs))
        return MilpModel(a, row_lo, row_hi, np.concatenate(self._lb) if n else np.zeros(0),
                         np.concatenate(self._ub) if n else np.zeros(0),
                         np.concatenate(self._int) if n else np.zeros(0, bool), c,
                         float(self.offset), dict(self._vars), dict(self._row_blocks),
                         dict(self._row_eqs), primal_heuristics, scip_settings)
