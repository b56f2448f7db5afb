"""Bezier curves of an arm (paper 001, §3.4, Eq. 19).

An arm is the polyline shoulder -> elbow -> wrist. Its ``N + 1 = 7`` control points lie on the polyline
at equal arc-length spacing (CP_0 = shoulder, CP_6 = wrist); the curve is the 6th-degree Bezier curve

    C(u) = sum_i B_{6,i}(u) CP_i,   B_{n,i}(u) = C(n, i) u^i (1 - u)^(n - i),   0 <= u <= 1      (19)

and it is split at u = k/6 into six pieces whose end points ``C(k/6)`` (k = 0..6) are the curve's
*sample points*. Shapes: points (..., 3), control points (7, 3).
"""

from __future__ import annotations

from math import comb

import numpy as np

DEGREE = 6
N_POINTS = DEGREE + 1


def bernstein_matrix(u: np.ndarray, degree: int = DEGREE) -> np.ndarray:
    """(len(u), degree + 1) matrix B[k, i] = B_{degree,i}(u_k)."""
    u = np.asarray(u, dtype=float)[:, None]
    i = np.arange(degree + 1)[None, :]
    binom = np.array([comb(degree, k) for k in range(degree + 1)], dtype=float)[None, :]
    return binom * u**i * (1.0 - u) ** (degree - i)


#: Sample parameters u = k/6 and their Bernstein matrix (7, 7).
SPLIT_U = np.arange(N_POINTS) / DEGREE
SPLIT_BERNSTEIN = bernstein_matrix(SPLIT_U)


def equidistant_control_points(polyline: np.ndarray, n: int = N_POINTS) -> np.ndarray:
    """(n, 3) points at equal arc-length spacing along a polyline (k, 3), first and last included."""
    seg = np.diff(polyline, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    s = np.linspace(0.0, cum[-1], n)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    t = (s - cum[idx]) / np.where(seg_len[idx] > 0, seg_len[idx], 1.0)
    points: np.ndarray = polyline[idx] + t[:, None] * seg[idx]
    return points


def evaluate(control_points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points C(u) (len(u), 3) of the Bezier curve with the given control points."""
    points: np.ndarray = bernstein_matrix(u, len(control_points) - 1) @ control_points
    return points


def arm_samples(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray) -> np.ndarray:
    """(7, 3) sample points C(k/6) of an arm's Bezier curve (Eq. 19 with equidistant control points)."""
    cp = equidistant_control_points(np.stack([shoulder, elbow, wrist]))
    samples: np.ndarray = SPLIT_BERNSTEIN @ cp
    return samples
