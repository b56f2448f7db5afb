"""Small, fast operations on 3-vectors.

``numpy.cross`` and ``numpy.linalg.norm`` cost 10–40 µs per call on single 3-vectors (axis handling),
which dominates the per-skeleton mapping budget (~1 ms). These do the same for one (3,) array
(:func:`unit` also for a stack of them).
"""

from __future__ import annotations

import math

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def norm3(a: np.ndarray) -> float:
    return math.sqrt(float(a @ a))


def clip1(x: float, lo: float = -1.0, hi: float = 1.0) -> float:
    return lo if x < lo else hi if x > hi else x


def unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` for a (3,) vector or along the last axis of a (..., 3) stack.

    Raises ``ValueError`` naming the vector when a length is zero or not finite: such a vector has no
    direction, and a silent NaN or zero "unit" vector would only fail later, far from the cause.
    """
    if v.ndim == 1:
        n = norm3(v)
        if not 0.0 < n < math.inf:
            raise ValueError(f"cannot normalise the vector {v} (length {n})")
        return v / n
    lengths = np.linalg.norm(v, axis=-1, keepdims=True)
    bad = ~((lengths > 0.0) & np.isfinite(lengths))
    if bad.any():
        k = tuple(int(i) for i in np.argwhere(bad[..., 0])[0])
        raise ValueError(f"cannot normalise the vector {v[k]} at index {k} (length {float(lengths[k][0])})")
    return v / lengths
