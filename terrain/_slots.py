"""The arc-slot kernel of ``graph.py``, compiled with numba (cached on disk)."""

from __future__ import annotations

import numpy as np
from numba import njit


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
    of non-empty slots. See graph.py for the rules.
    """
    m = base.shape[0]
    n_slots = step.shape[0]
    arcs = 0
    for n in range(m):
        b = base[n]
        for o in range(n_slots):
            k = ids[b + step[o]]
            t = 0.0
            if k >= 0:
                t = t_fine[o, near[k]]
            elif refine > 1 and coarse[n] and planar[o] != 0:
                ok = True
                for q in range(1, refine):
                    if not (free[b + q * planar[o]] and free[b + layer[o] + q * planar[o]]):
                        ok = False
                        break
                if ok:
                    k = ids[b + layer[o] + refine * planar[o]]
                    if k >= 0:
                        t = t_coarse[o, near[k]]
            if k < 0:
                k = n
                t = 0.0
            else:
                arcs += 1
            indices[n * n_slots + o] = k
            data[n * n_slots + o] = t
    return arcs


def fill_slots_numpy(ids: np.ndarray, free: np.ndarray, near: np.ndarray, base: np.ndarray,
                     coarse: np.ndarray, step: np.ndarray, planar: np.ndarray,
                     layer: np.ndarray, refine: int, t_fine: np.ndarray, t_coarse: np.ndarray,
                     indices: np.ndarray, data: np.ndarray) -> int:
    """:func:`fill_slots` in numpy, one slot at a time over all nodes (same output).

    For small windows: loading the compiled kernel (numba's import and its disk
    cache) costs about a second per process, more than this takes below a few
    hundred thousand nodes (``graph.NUMPY_MAX_NODES``).
    """
    m, n_slots = base.shape[0], step.shape[0]
    tails = indices[:m * n_slots].reshape(m, n_slots)
    times = data[:m * n_slots].reshape(m, n_slots)
    own = np.arange(m, dtype=indices.dtype)
    arcs = 0
    for o in range(n_slots):
        k = ids[base + step[o]]                     # a copy (fancy indexing)
        t = np.where(k >= 0, t_fine[o][near[np.maximum(k, 0)]], 0.0)
        if refine > 1 and planar[o] != 0:
            sel = np.flatnonzero((k < 0) & coarse)
            b = base[sel]
            ok = np.ones(len(sel), bool)
            for q in range(1, refine):
                ok &= free[b + q * planar[o]] & free[b + layer[o] + q * planar[o]]
            sel, b = sel[ok], b[ok]
            far = ids[b + layer[o] + refine * planar[o]]
            hit = far >= 0
            k[sel[hit]] = far[hit]
            t[sel[hit]] = t_coarse[o][near[far[hit]]]
        empty = k < 0
        arcs += m - int(empty.sum())
        tails[:, o] = np.where(empty, own, k)
        times[:, o] = np.where(empty, 0.0, t)
    return arcs
