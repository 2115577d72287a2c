"""The numpy arc-slot fill of ``graph.py`` for small windows (no numba import: a
process that builds only small maps never loads it)."""

from __future__ import annotations

import numpy as np


def fill_slots_numpy(ids: np.ndarray, free: np.ndarray, near: np.ndarray, base: np.ndarray,
                     coarse: np.ndarray, step: np.ndarray, planar: np.ndarray,
                     layer: np.ndarray, refine: int, t_fine: np.ndarray, t_coarse: np.ndarray,
                     indices: np.ndarray, data: np.ndarray) -> int:
    """:func:`._slots.fill_slots` in numpy, one slot at a time over all nodes (same output).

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
