"""The node graph of a decomposition, as a sparse matrix for scipy's Dijkstra.

Every node has 26 arc slots, one per lattice direction ``o`` in {-1, 0, 1}^3:

- when the fine neighbour at ``o`` is a node, the slot is the fine arc to it;
- otherwise, for a node on the coarse lattice and a horizontal ``o``, the slot
  is the coarse arc to the coarse neighbour at ``refine * o``, provided every
  fine point it passes over is free (in both end layers);
- otherwise the slot is empty.

Near obstacles (where fine nodes exist) the graph therefore has the fine
spacing, in the open the coarse one, and the two meet without gaps: a coarse
arc and the fine arcs it would shadow are never both present. The time of an
arc k -> n is ``max(h / v_k, |dz| / v_climb)``: the thesis's "length divided by
the reference velocity of node k" (§2.3) for level arcs, with climbs limited
by the vertical reference speed.

The matrix is stored transposed for a search that starts at the goal:
``G[n, k]`` is the time of the arc k -> n, so that ``dijkstra(G, indices=goal)``
gives every node's time *to* the goal. Because the slots are symmetric, the
row of node n lists, slot by slot, the nodes k that reach n. Empty slots are
self-loops of zero time, which no shortest path uses; the fixed number of
slots per row lets the CSR arrays be written layer by layer in place, with no
sort and no copy. The slot loop is a small numba kernel: in numpy it took
about 3x the search time on a 3-million-node window, compiled it takes a
sixth of it (figures in docs/benchmarks.md); small windows use the numpy
loop (same arrays), as loading the kernel costs more than they take.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .lattice import Decomposition

OFFSETS = np.array([o for o in itertools.product((-1, 0, 1), repeat=3) if any(o)])  # (26, 3)
N_SLOTS = len(OFFSETS)
# below this many nodes the numpy slot loop beats loading the compiled one (numba's import
# and disk cache, about a second per process): tests/bench/speed.py
NUMPY_MAX_NODES = 200_000
# from this many nodes on the search generates the arcs as it goes instead of building the
# matrix (26 slots x 12 bytes a node): a 20,000 ft window of 3.2 M nodes needs 1.0 GB less
IMPLICIT_MIN_NODES = 1_000_000
BUCKET_SHARE = 0.999        # the matrix-free search's bucket width, of the shortest arc time


def arc_time_s(pa: NDArray, pb: NDArray, speed_fps: NDArray, climb_fps: float) -> NDArray:
    """Time of the arcs pa -> pb flown at ``speed_fps`` (the tail's reference speed)."""
    d = pb - pa
    return np.maximum(np.hypot(d[:, 0], d[:, 1]) / speed_fps, np.abs(d[:, 2]) / climb_fps)


def layer_step_ft(z_ft: NDArray) -> float:
    if len(z_ft) < 2:
        return 0.0
    steps = np.diff(z_ft)
    if not np.allclose(steps, steps[0]):
        raise ValueError("CTG layers must be evenly spaced")
    return float(steps[0])


def slot_times(dec: Decomposition, scale_ft: float, speeds_fps: NDArray, climb_fps: float
               ) -> NDArray:
    """(26, 2) time of the arc in each slot at ``scale_ft`` spacing, for speed class 0/1."""
    h = np.hypot(OFFSETS[:, 1], OFFSETS[:, 2]) * scale_ft
    dz = np.abs(OFFSETS[:, 0]) * layer_step_ft(dec.window.z_ft)
    return np.maximum(h[:, None] / speeds_fps[None, :], (dz / climb_fps)[:, None])


def node_ids(active: NDArray) -> NDArray:
    """(nl, ni, nj) int32 node number of every active point (C order), -1 elsewhere."""
    ids = np.full(active.shape, -1, np.int32)
    ids[active] = np.arange(int(active.sum()), dtype=np.int32)
    return ids


def slot_inputs(dec: Decomposition, idx: NDArray, slow_fps: float, fast_fps: float,
                climb_fps: float) -> tuple[Any, ...]:
    """The arguments the slot rules read (``_slots._slot``): padded lattice, strides, times."""
    r = dec.window.refine
    pad = ((1, 1), (r, r), (r, r))
    ids = np.pad(node_ids(dec.active), pad, constant_values=-1)
    free = np.pad(dec.free, pad, constant_values=False)
    strides = np.array([ids.shape[1] * ids.shape[2], ids.shape[2], 1])
    base = (idx + np.array([1, r, r])) @ strides
    coarse = (idx[:, 1] % r == 0) & (idx[:, 2] % r == 0)
    speeds = np.array([fast_fps, slow_fps])
    return (ids.ravel(), free.ravel(), dec.near[dec.active].astype(np.int8), base, coarse,
            OFFSETS @ strides, OFFSETS[:, 1] * strides[1] + OFFSETS[:, 2], OFFSETS[:, 0] * strides[0],
            r, slot_times(dec, dec.window.fine_ft, speeds, climb_fps),
            slot_times(dec, dec.window.coarse_ft, speeds, climb_fps))


def build_graph(dec: Decomposition, idx: NDArray, slow_fps: float, fast_fps: float,
                climb_fps: float, goal_tails: NDArray, goal_times: NDArray
                ) -> tuple[sp.csr_array, int]:
    """The (M+1, M+1) transposed arc-time matrix; the last row/column is the goal.

    ``idx`` (M, 3) are the lattice indices of the nodes (C order); the goal row
    lists ``goal_tails`` with ``goal_times``. Returns the matrix and the number
    of real (non-empty) arcs.
    """
    m = len(idx)
    if m <= NUMPY_MAX_NODES:
        from ._slots_numpy import fill_slots_numpy as fill_slots
    else:
        from ._slots import fill_slots
    n_goal = len(goal_tails)
    if m * N_SLOTS + n_goal >= 2**31:
        raise ValueError("CTG graph too large for 32-bit sparse indices")
    indices = np.empty(m * N_SLOTS + n_goal, np.int32)
    data = np.empty(m * N_SLOTS + n_goal, np.float64)
    args: tuple[Any, ...] = (*slot_inputs(dec, idx, slow_fps, fast_fps, climb_fps), indices, data)
    n_arcs = fill_slots(*args)
    indices[m * N_SLOTS:] = goal_tails
    data[m * N_SLOTS:] = goal_times
    indptr = np.empty(m + 2, np.int32)      # int32 like indices: scipy then copies nothing
    indptr[:m + 1] = np.arange(m + 1, dtype=np.int32) * N_SLOTS
    indptr[m + 1] = m * N_SLOTS + n_goal
    graph = sp.csr_array((data, indices, indptr), shape=(m + 1, m + 1), copy=False)
    return graph, n_arcs + n_goal


def implicit_search(dec: Decomposition, idx: NDArray, slow_fps: float, fast_fps: float,
                    climb_fps: float, goal_tails: NDArray, goal_times: NDArray
                    ) -> tuple[NDArray, NDArray, int]:
    """(dist, predecessors, arcs) of the search from the goal on the graph
    :func:`build_graph` would build, generated arc by arc as nodes settle: no matrix
    (about 300 bytes a node for large windows), for windows of IMPLICIT_MIN_NODES or more.

    The search runs over the lattice stored layer-fastest (:func:`column_inputs`: a
    node's 26 neighbours lie in a few cache lines, not in three layers 160,000 nodes
    apart) and its answers are put back in the map's node order."""
    from ._slots import bucket_search
    from ._slots import implicit_search as heap_search

    perm, inv, inputs = column_inputs(dec, idx, slow_fps, fast_fps, climb_fps)
    args: tuple[Any, ...] = (*inputs, inv[np.asarray(goal_tails, np.int64)].astype(np.int64),
                             np.asarray(goal_times, np.float64))
    t_fine, t_coarse = args[9], args[10]
    used = OFFSETS[:, 0] == 0 if dec.active.shape[0] == 1 else np.ones(len(OFFSETS), bool)
    shortest = float(min(t_fine[used].min(), t_coarse[used].min()))
    if shortest <= 0.0:         # layers at one altitude: arcs of no time, the heap's order
        dist, pred, arcs = heap_search(*args)
    else:   # buckets narrower than the shortest arc (room for rounding): Dinitz's exact rule
        width: tuple[Any, ...] = (BUCKET_SHARE * shortest,)
        dist, pred, arcs = bucket_search(*args, *width)
    m = len(idx)
    back = np.append(inv, m)                        # map order -> search order (goal: m)
    to_map = np.append(perm, m).astype(np.int32)    # search order -> map order
    pred = pred[back]
    return dist[back], np.where(pred >= 0, to_map[np.maximum(pred, 0)], pred), arcs


def column_inputs(dec: Decomposition, idx: NDArray, slow_fps: float, fast_fps: float,
                  climb_fps: float) -> tuple[NDArray, NDArray, tuple[Any, ...]]:
    """:func:`slot_inputs` with the lattice stored (north, east, layer), layer fastest, and
    the nodes numbered in that order: (perm, inv, inputs), node ``perm[n]`` of the map is
    node n of the search and ``inv`` the inverse. No sort: the transposed lattice read
    in its own order is the new numbering."""
    r = dec.window.refine
    nl, ni, nj = dec.active.shape
    old = node_ids(dec.active).transpose(1, 2, 0)
    ids = np.full((ni + 2 * r, nj + 2 * r, nl + 2), -1, np.int32)
    inner = ids[r:r + ni, r:r + nj, 1:1 + nl]
    inner[...] = old
    base = np.flatnonzero(ids >= 0)                 # the nodes, in the new order
    perm = ids.ravel()[base].astype(np.int64)       # their map numbers
    ids.ravel()[base] = np.arange(len(base), dtype=np.int32)
    inv = np.empty(len(idx), np.int64)
    inv[perm] = np.arange(len(idx))
    free = np.zeros(ids.shape, bool)
    free[r:r + ni, r:r + nj, 1:1 + nl] = dec.free.transpose(1, 2, 0)
    strides = np.array([ids.shape[1] * ids.shape[2], ids.shape[2], 1])   # north, east, layer
    i, rest = np.divmod(base, strides[0])
    coarse = ((i - r) % r == 0) & ((rest // strides[1] - r) % r == 0)
    planar = OFFSETS[:, 1] * strides[0] + OFFSETS[:, 2] * strides[1]
    layer = OFFSETS[:, 0] * strides[2]
    speeds = np.array([fast_fps, slow_fps])
    near = dec.near.transpose(1, 2, 0)[dec.active.transpose(1, 2, 0)].astype(np.int8)
    return perm, inv, (ids.ravel(), free.ravel(), near, base, coarse, planar + layer, planar,
                       layer, r, slot_times(dec, dec.window.fine_ft, speeds, climb_fps),
                       slot_times(dec, dec.window.coarse_ft, speeds, climb_fps))
