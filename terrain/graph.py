"""The node graph of a decomposition, as a sparse matrix for scipy's Dijkstra.

Arcs join nodes that are lattice neighbours: coarse arcs (26-neighbourhood at
the coarse spacing) between coarse nodes whose intermediate fine points are
all free, and fine arcs (26-neighbourhood at the fine spacing) touching a
fine node. The time of an arc k -> n is ``max(h / v_k, |dz| / v_climb)``: the
thesis's "length divided by the reference velocity of node k" (§2.3) for level
arcs, with climbs limited by the vertical reference speed.

The matrix is stored transposed for a search that starts at the goal:
``G[n, k]`` is the time of the arc k -> n, so that ``dijkstra(G, indices=goal)``
gives every node's time *to* the goal.

Node numbering: coarse nodes first (C order of the coarse sub-lattice), then
fine nodes (C order of the fine lattice). The coarse block is built row by
row straight into CSR form from shifted views of the lattice (no sort), which
keeps graph construction below the search time itself.
"""

from __future__ import annotations

import itertools

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .lattice import Decomposition

OFFSETS = np.array([o for o in itertools.product((-1, 0, 1), repeat=3) if any(o)])  # (26, 3)
_IS_HALF = np.array([tuple(o) > (0, 0, 0) for o in OFFSETS])


def number_nodes(dec: Decomposition) -> tuple[NDArray, NDArray]:
    """(lattice index (M, 3) of every node, id lattice (nl, ni, nj) int32 with -1 elsewhere)."""
    r = dec.window.refine
    coarse = np.zeros(dec.active.shape, bool)
    coarse[:, ::r, ::r] = True
    c_idx = np.argwhere(dec.active[:, ::r, ::r]) * np.array([1, r, r])
    f_idx = np.argwhere(dec.active & ~coarse)
    idx = np.concatenate([c_idx, f_idx]).astype(np.intp)
    ids = np.full(dec.active.shape, -1, np.int32)
    ids[tuple(idx.T)] = np.arange(len(idx), dtype=np.int32)
    return idx, ids


def node_speeds(dec: Decomposition, idx: NDArray, slow_fps: float, fast_fps: float) -> NDArray:
    """Reference speed of every node: slow near obstacles, fast elsewhere."""
    return np.where(dec.near[tuple(idx.T)], slow_fps, fast_fps)


def arc_time_s(pa: NDArray, pb: NDArray, speed_fps: NDArray, climb_fps: float) -> NDArray:
    """Time of the arcs pa -> pb flown at ``speed_fps`` (the tail's reference speed)."""
    d = pb - pa
    return np.maximum(np.hypot(d[:, 0], d[:, 1]) / speed_fps, np.abs(d[:, 2]) / climb_fps)


def _layer_step(dec: Decomposition) -> float:
    z = dec.window.z_ft
    if len(z) < 2:
        return 0.0
    steps = np.diff(z)
    if not np.allclose(steps, steps[0]):
        raise ValueError("CTG layers must be evenly spaced")
    return float(steps[0])


def _view(padded: NDArray, pad: tuple[int, int, int], off: tuple[int, int, int],
          shape: tuple[int, ...], step: int = 1) -> NDArray:
    """The neighbour at ``off`` (lattice units) of every point, from a padded array."""
    (pl, pi, pj), (dl, di, dj) = pad, off
    nl, ni, nj = shape
    return padded[pl + dl: pl + dl + nl, pi + di: pi + di + (ni - 1) * step + 1: step,
                  pj + dj: pj + dj + (nj - 1) * step + 1: step]


def _clear_directions(free: NDArray, r: int, shape: tuple[int, int, int]) -> dict:
    """For each planar direction, whether the fine points between a coarse point and its
    coarse neighbour are free: (nl + 2, ci, cj) bool, padded by one layer each side."""
    if r == 1:
        return {}
    fpad = np.pad(free, ((0, 0), (r, r), (r, r)), constant_values=False)
    out = {}
    for di, dj in itertools.product((-1, 0, 1), repeat=2):
        if (di, dj) == (0, 0):
            continue
        ok = np.ones(shape, bool)
        for k in range(1, r):
            ok &= _view(fpad, (0, r, r), (0, k * di, k * dj), shape, r)
        out[(di, dj)] = np.pad(ok, ((1, 1), (0, 0), (0, 0)), constant_values=False)
    return out


def coarse_block(dec: Decomposition, ids: NDArray, n_coarse: int, near_col: NDArray,
                 times: NDArray, shape: int) -> sp.csr_array:
    """Coarse-coarse arcs as CSR rows 0..n_coarse-1 of a (shape, shape) matrix.

    ``times[o, s]`` is the time of offset ``o`` flown at speed class ``s``
    (0 fast, 1 slow); ``near_col`` (M,) the speed class of every node.
    """
    r = dec.window.refine
    sub = ids[:, ::r, ::r]
    padded = np.pad(sub, 1, constant_values=-1)
    clear = _clear_directions(dec.free, r, sub.shape)
    table = np.empty(sub.shape + (len(OFFSETS),), np.int32)
    for o, (dl, di, dj) in enumerate(OFFSETS):
        nb = _view(padded, (1, 1, 1), (dl, di, dj), sub.shape)
        if (di, dj) in clear:    # intermediate fine points free in both end layers
            ok = clear[(di, dj)]
            nb = np.where(ok[1:-1] & _view(ok, (1, 0, 0), (dl, 0, 0), sub.shape), nb, -1)
        table[..., o] = nb
    table = table[sub >= 0]                       # rows in node-id order (coarse first)
    mask = table >= 0
    cols = table[mask]
    offs = np.broadcast_to(np.arange(len(OFFSETS), dtype=np.int8), mask.shape)[mask]
    indptr = np.zeros(shape + 1, np.int64)
    indptr[1:n_coarse + 1] = np.cumsum(mask.sum(axis=1))
    indptr[n_coarse + 1:] = indptr[n_coarse]
    data = times[offs, near_col[cols]]
    return sp.csr_array((data, cols, indptr), shape=(shape, shape))


def fine_triples(dec: Decomposition, idx: NDArray, ids: NDArray, n_coarse: int
                 ) -> tuple[NDArray, NDArray, NDArray]:
    """Undirected fine arcs touching a fine node: (a, b, offset index)."""
    fine = idx[n_coarse:]
    if not len(fine):
        e = np.zeros(0, np.intp)
        return e, e, e
    shape = np.array(ids.shape)
    a_ids = np.arange(n_coarse, len(idx))
    out_a, out_b, out_o = [], [], []
    for o, off in enumerate(OFFSETS):
        q = fine + off
        inb = np.all((q >= 0) & (q < shape), axis=1)
        b = ids[tuple(q[inb].T)]
        # each fine-fine pair once (half the offsets); fine-coarse pairs from the fine side
        valid = (b >= 0) & ((b < n_coarse) | _IS_HALF[o])
        out_a.append(a_ids[inb][valid])
        out_b.append(b[valid])
        out_o.append(np.full(int(valid.sum()), o))
    return np.concatenate(out_a), np.concatenate(out_b), np.concatenate(out_o)


def build_graph(dec: Decomposition, idx: NDArray, ids: NDArray, near: NDArray,
                slow_fps: float, fast_fps: float, climb_fps: float, extra_rows: int = 0
                ) -> sp.csr_array:
    """The transposed arc-time matrix, with ``extra_rows`` empty rows/cols at the end."""
    r = dec.window.refine
    n_coarse = int((dec.active[:, ::r, ::r]).sum())
    size = len(idx) + extra_rows
    speeds = np.array([fast_fps, slow_fps])
    dz = np.abs(OFFSETS[:, 0]) * _layer_step(dec)

    def times(scale_ft: float) -> NDArray:
        h = np.hypot(OFFSETS[:, 1], OFFSETS[:, 2]) * scale_ft
        return np.maximum(h[:, None] / speeds[None, :], (dz / climb_fps)[:, None])

    near_col = near.astype(np.intp)
    g = coarse_block(dec, ids, n_coarse, near_col, times(dec.window.coarse_ft), size)
    a, b, o = fine_triples(dec, idx, ids, n_coarse)
    if len(a):
        t_f = times(dec.window.fine_ft)
        rows = np.concatenate([b, a])                 # head
        cols = np.concatenate([a, b])                 # tail
        data = np.concatenate([t_f[o, near_col[a]], t_f[o, near_col[b]]])
        g = g + sp.csr_array((data, (rows, cols)), shape=(size, size))
    return g
