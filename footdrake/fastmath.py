"""Small numpy helpers for the decision's hot path, where a call's fixed cost dominates.

Inside a walk each decision starts with cold caches (the physics ran in between), and
then every *distinct* numpy function it calls costs several microseconds to bring back,
beyond its own work (docs/performance.md).  So the hot path keeps to a
small set: ufuncs and their ``reduce``, indexing and ``empty``; no einsum, ``np.where``,
``np.clip``, ``np.stack``, ``np.concatenate``, ``np.full`` or shape helpers.

And no reduction over a short last axis (``a.sum(-1)``, ``a.min(-1)``, ``a.all(-1)`` of a
(135, 3) array): numpy runs one inner loop per row, and on a decision's arrays that costs
5-13 us, where ``reduce_last``'s two or three elementwise calls over the columns cost 1-3 us.
"""

from __future__ import annotations

import numpy as np


def select(mask: np.ndarray, a: np.ndarray, b) -> np.ndarray:
    """np.where(mask, a, b) for a mask over the leading axes of ``a`` (its shape's first
    mask.ndim entries), ``b`` broadcast against ``a``: a new array, b's entries replaced by
    a's where the mask holds (by index assignment, exact)."""
    out = np.empty(a.shape)
    out[...] = b
    lead = mask.size
    i = mask.reshape(-1).nonzero()[0]
    out.reshape(lead, -1)[i] = a.reshape(lead, -1)[i]
    return out


def clip_inplace(a, lo, hi):
    """np.clip(a, lo, hi) written into ``a`` when it is an array (returned), a new value
    when it is a scalar.  np.clip's Python wrapper costs several times the clipping itself
    on the arrays of one decision (hundreds of elements)."""
    if isinstance(a, np.ndarray) and a.ndim:
        return np.maximum(np.minimum(a, hi, out=a), lo, out=a)
    return min(max(a, lo), hi)


def reduce_last(ufunc: np.ufunc, a: np.ndarray) -> np.ndarray:
    """``ufunc.reduce(a, axis=-1)`` as elementwise calls over the last axis's columns,
    in order: ((a0 op a1) op a2) op ...

    Exact for np.minimum, np.maximum, np.logical_and and np.logical_or.  For np.add it is
    the same sum bit for bit when the axis is shorter than 8 (numpy then adds in order
    too; beyond, numpy sums pairwise), which is all that the callers ask of it.
    """
    a = np.asarray(a)
    k = a.shape[-1]
    if a.ndim == 1 or k < 2:
        return ufunc.reduce(a, axis=-1)
    out = ufunc(a[..., 0], a[..., 1])
    for j in range(2, k):
        ufunc(out, a[..., j], out=out)
    return out

