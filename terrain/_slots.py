"""The arc-slot kernels of ``graph.py``: the matrix fill and the matrix-free search (numba,
cached on disk). The numpy fill for small windows is in ``_slots_numpy.py``, so that a
process building only small maps never imports numba."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _slots_of(n: int, ids: np.ndarray, free: np.ndarray, near: np.ndarray, base: np.ndarray,
              coarse: np.ndarray, step: np.ndarray, planar: np.ndarray, layer: np.ndarray,
              refine: int, t_fine: np.ndarray, t_coarse: np.ndarray, tails: np.ndarray,
              times: np.ndarray) -> None:  # pragma: no cover - compiled
    """The (tail, time) of each of node ``n``'s slots into ``tails``/``times`` (26,); tail
    -1 where the slot is empty. The rules of graph.py, written once for the matrix
    (:func:`fill_slots`) and the searches; one call a node, not one a slot (a compiled
    call taking eleven arrays costs some 25 times the slot itself)."""
    b = base[n]
    for o in range(step.shape[0]):
        k = ids[b + step[o]]
        tails[o], times[o] = -1, 0.0
        if k >= 0:
            tails[o], times[o] = k, t_fine[o, near[k]]
        elif refine > 1 and coarse[n] and planar[o] != 0:
            clear = True
            for q in range(1, refine):
                if not (free[b + q * planar[o]] and free[b + layer[o] + q * planar[o]]):
                    clear = False
                    break
            if clear:
                k = ids[b + layer[o] + refine * planar[o]]
                if k >= 0:
                    tails[o], times[o] = k, t_coarse[o, near[k]]


@njit(cache=True, nogil=True)
def fill_slots(ids: np.ndarray, free: np.ndarray, near: np.ndarray, base: np.ndarray,
               coarse: np.ndarray, step: np.ndarray, planar: np.ndarray, layer: np.ndarray,
               refine: int, t_fine: np.ndarray, t_coarse: np.ndarray, indices: np.ndarray,
               data: np.ndarray) -> int:  # pragma: no cover - compiled
    """Fill ``indices``/``data`` (M * 26) with the tail and time of every node's slots.

    ``ids``/``free`` are the padded lattice, flat; ``base`` (M,) each node's flat
    index; ``step``, ``planar``, ``layer`` (26,) the flat stride of each slot,
    of its horizontal part and of its vertical part; ``t_fine``/``t_coarse``
    (26, 2) slot times by the tail's speed class ``near``. Returns the number
    of non-empty slots (an empty one is a self-loop of zero time). See graph.py.
    """
    m = base.shape[0]
    n_slots = step.shape[0]
    tails, times = np.empty(n_slots, np.int64), np.empty(n_slots)
    arcs = 0
    for n in range(m):
        _slots_of(n, ids, free, near, base, coarse, step, planar, layer, refine, t_fine, t_coarse,
                  tails, times)
        for o in range(n_slots):
            k, t = tails[o], times[o]
            if k < 0:
                k, t = n, 0.0
            else:
                arcs += 1
            indices[n * n_slots + o] = k
            data[n * n_slots + o] = t
    return arcs


@njit(cache=True, nogil=True)
def _swap(hk: np.ndarray, hn: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:  # pragma: no cover
    """Exchange heap slots i and j, keeping each node's slot in ``pos``."""
    hk[i], hk[j] = hk[j], hk[i]
    hn[i], hn[j] = hn[j], hn[i]
    pos[hn[i]] = i
    pos[hn[j]] = j


@njit(cache=True, nogil=True)
def _sift_up(hk: np.ndarray, hn: np.ndarray, pos: np.ndarray, i: int) -> None:  # pragma: no cover
    while i > 0:
        parent = (i - 1) // 2
        if hk[parent] <= hk[i]:
            break
        _swap(hk, hn, pos, parent, i)
        i = parent


@njit(cache=True, nogil=True)
def _pop(hk: np.ndarray, hn: np.ndarray, pos: np.ndarray, size: int) -> int:  # pragma: no cover
    top = hn[0]
    pos[top] = -2                                   # settled
    size -= 1
    if size > 0:
        hk[0], hn[0] = hk[size], hn[size]
        pos[hn[0]] = 0
        i = 0
        while True:
            left, right, least = 2 * i + 1, 2 * i + 2, i
            if left < size and hk[left] < hk[least]:
                least = left
            if right < size and hk[right] < hk[least]:
                least = right
            if least == i:
                break
            _swap(hk, hn, pos, least, i)
            i = least
    return top


@njit(cache=True, nogil=True)
def implicit_search(ids: np.ndarray, free: np.ndarray, near: np.ndarray, base: np.ndarray,
                    coarse: np.ndarray, step: np.ndarray, planar: np.ndarray, layer: np.ndarray,
                    refine: int, t_fine: np.ndarray, t_coarse: np.ndarray,
                    goal_tails: np.ndarray, goal_times: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover - compiled
    """What ``csgraph.dijkstra`` returns from the goal on the matrix :func:`fill_slots`
    builds, without the matrix: (dist (M+1,), predecessors (M+1,), arcs scanned).

    Node M is the goal; a node's arcs are generated when it is settled (binary heap
    with decrease-key). Predecessors are -9999 where none (csgraph's convention).
    Ties between equal times may pick another, equally short, predecessor.
    """
    m = base.shape[0]
    n_slots = step.shape[0]
    dist = np.full(m + 1, np.inf)
    pred = np.full(m + 1, -9999, np.int32)
    hk = np.empty(m + 1)
    hn = np.empty(m + 1, np.int32)
    pos = np.full(m + 1, -1, np.int32)              # -1 unseen, -2 settled, else heap slot
    hk[0], hn[0], pos[m], size = 0.0, m, 0, 1
    dist[m] = 0.0
    arcs = 0
    node_tails, node_times = np.empty(n_slots, np.int64), np.empty(n_slots)
    while size > 0:
        n = _pop(hk, hn, pos, size)
        size -= 1
        dn = dist[n]
        if n == m:
            tails, times = goal_tails, goal_times
        else:
            tails, times = node_tails, node_times
            _slots_of(n, ids, free, near, base, coarse, step, planar, layer, refine, t_fine,
                      t_coarse, tails, times)
        for o in range(len(tails)):
            k, t = tails[o], times[o]
            if k < 0:
                continue
            arcs += 1
            if pos[k] == -2 or dn + t >= dist[k]:
                continue
            dist[k] = dn + t
            pred[k] = n
            if pos[k] == -1:
                hk[size], hn[size], pos[k] = dist[k], k, size
                size += 1
            else:
                hk[pos[k]] = dist[k]
            _sift_up(hk, hn, pos, pos[k])
    return dist, pred, arcs


@njit(cache=True, nogil=True)
def _unlink(head: np.ndarray, nxt: np.ndarray, prv: np.ndarray, k: int, slot: int) -> None:  # pragma: no cover
    """Take node k out of bucket ``slot``'s list."""
    if prv[k] >= 0:
        nxt[prv[k]] = nxt[k]
    else:
        head[slot] = nxt[k]
    if nxt[k] >= 0:
        prv[nxt[k]] = prv[k]


@njit(cache=True, nogil=True)
def bucket_search(ids: np.ndarray, free: np.ndarray, near: np.ndarray, base: np.ndarray,
                  coarse: np.ndarray, step: np.ndarray, planar: np.ndarray, layer: np.ndarray,
                  refine: int, t_fine: np.ndarray, t_coarse: np.ndarray,
                  goal_tails: np.ndarray, goal_times: np.ndarray, width: float
                  ) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover - compiled
    """:func:`implicit_search` with buckets of time in place of the heap (Dinitz's rule).

    Every lattice arc takes at least ``width`` (less than the shortest arc time), so
    a node whose time falls in the lowest bucket not yet emptied can no longer be
    improved: every node that could improve it is in an earlier bucket, already
    settled. The bucket's nodes are settled in any order, each node's time is the
    same minimum over the same settled predecessors as in the heap's order (the
    same floats), and no heap is kept. A node sits in one bucket at a time (lists
    linked both ways, so a decrease moves it in O(1)); the buckets are a ring
    longer than the longest arc over ``width``.
    """
    m = base.shape[0]
    n_slots = step.shape[0]
    t_max = max(t_fine.max(), t_coarse.max(), goal_times.max() if len(goal_times) else 0.0)
    ring = int(t_max / width) + 3
    dist = np.full(m + 1, np.inf)
    pred = np.full(m + 1, -9999, np.int32)
    head = np.full(ring, -1, np.int32)
    nxt = np.full(m + 1, -1, np.int32)
    prv = np.full(m + 1, -1, np.int32)
    where = np.full(m + 1, -1, np.int64)            # -1 unseen, -2 settled, else its bucket
    dist[m], where[m] = 0.0, -2
    queued, arcs, cur = 0, 0, -1
    node_tails, node_times = np.empty(n_slots, np.int64), np.empty(n_slots)
    n = m
    while True:
        dn = dist[n]
        if n == m:
            tails, times = goal_tails, goal_times
        else:
            tails, times = node_tails, node_times
            _slots_of(n, ids, free, near, base, coarse, step, planar, layer, refine, t_fine,
                      t_coarse, tails, times)
        for o in range(len(tails)):
            k, t = tails[o], times[o]
            if k < 0:
                continue
            arcs += 1
            if where[k] == -2 or dn + t >= dist[k]:
                continue
            dist[k] = dn + t
            pred[k] = n
            b = int(dist[k] / width)
            if where[k] >= 0:
                _unlink(head, nxt, prv, k, where[k] % ring)
            else:
                queued += 1
            slot = b % ring
            prv[k], nxt[k] = -1, head[slot]
            if head[slot] >= 0:
                prv[head[slot]] = k
            head[slot] = k
            where[k] = b
            if cur < 0 or b < cur:
                cur = b                              # only while the goal's arcs are laid
        if queued == 0:
            break
        while head[cur % ring] < 0:
            cur += 1
        n = head[cur % ring]
        _unlink(head, nxt, prv, n, cur % ring)
        where[n] = -2
        queued -= 1
    return dist, pred, arcs

