"""Small, fast operations on single 3-vectors.

``numpy.cross`` and ``numpy.linalg.norm`` cost 10–40 µs per call on single 3-vectors (axis handling),
which dominates the per-skeleton mapping budget (~1 ms). These do the same for one (3,) array.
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
