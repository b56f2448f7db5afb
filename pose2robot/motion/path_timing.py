"""Fastest timing of a fixed path under joint velocity and acceleration limits: a forward/backward pass.

The path ``P(s)``, ``s`` in [0, 1], is sampled at ``N + 1`` equally spaced knots (``ds = 1 / N``). The timing
is the path speed squared ``x = s_dot^2`` at the knots with a constant path acceleration ``u_i`` on segment
``i`` (so ``x_{i+1} = x_i + 2 u_i ds``, the discretisation of TOPP-RA). The joint motion is
``q' = P' s_dot`` and ``q'' = P' u + P'' x``, so every limit is linear in (x, u):

    velocity       P'_j^2 x <= v_j^2
    acceleration   -a_j <= P'_j u_i + P''_j x <= a_j      at both ends of segment i (knots i and i + 1)

With ``u_i = (x_{i+1} - x_i) / (2 ds)`` both ends' constraints are linear in the unknown neighbour, so each
step of the passes is an interval intersection over the joints (no iteration):

1. **backward** from ``x_N = 0`` (rest at the end): the largest ``x_i`` from which the robot can still
   brake to ``x_{i+1}`` within the limits at both knots;
2. **forward** from ``x_0 = 0`` (rest at the start): the largest ``x_{i+1}`` reachable from ``x_i`` within
   the limits at both knots and not above the backward profile.

This is the classical numerical-integration TOPP (Bobrow et al. 1985, Pham 2014) on the same
discretisation as TOPP-RA; ``topp.py`` runs ``toppra`` itself as the independent bound (c). Between knots
the constraints are not checked here: the robot model (``execution.execute``) is the judge, and the
optimiser (``optimise.ours``) scales the limits it hands this pass until the robot model finds no limit hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput

_TINY = 1e-12


@dataclass(frozen=True, eq=False)
class PassResult:
    """``x`` (N + 1,) path speed squared at the knots; ``stuck`` knots where the forward pass found no
    admissible step (the limits could not be met there; 0 for a feasible profile)."""

    x: np.ndarray
    stuck: int


def _interval(coef: np.ndarray, lo_rhs: np.ndarray, hi_rhs: np.ndarray) -> tuple[float, float]:
    """The y with ``lo_rhs_j <= coef_j y <= hi_rhs_j`` for every j: an interval (lo, hi), possibly empty."""
    lo, hi = -np.inf, np.inf
    pos, neg, zero = coef > _TINY, coef < -_TINY, np.abs(coef) <= _TINY
    if pos.any():
        lo = max(lo, float(np.max(lo_rhs[pos] / coef[pos])))
        hi = min(hi, float(np.min(hi_rhs[pos] / coef[pos])))
    if neg.any():
        lo = max(lo, float(np.max(hi_rhs[neg] / coef[neg])))
        hi = min(hi, float(np.min(lo_rhs[neg] / coef[neg])))
    if zero.any() and (np.any(lo_rhs[zero] > 0) or np.any(hi_rhs[zero] < 0)):
        return np.inf, -np.inf
    return lo, hi


def velocity_bound(dp: np.ndarray, v_max: np.ndarray) -> np.ndarray:
    """(N + 1,) the largest x with every ``|P'_j| sqrt(x) <= v_j`` (``v_max`` (J,) or (N + 1, J))."""
    return np.min((v_max / np.maximum(np.abs(dp), _TINY)) ** 2, axis=1)


def acceleration_bound(dp: np.ndarray, ddp: np.ndarray, a_max: np.ndarray, x_cap: np.ndarray) -> np.ndarray:
    """(N + 1,) the largest x <= ``x_cap`` for which some u meets ``|P' u + P'' x| <= a`` (the set of
    admissible (x, u) is a convex polygon, so its x-range is [0, bound]; found by bisection). ``a_max`` (J,)
    or (N + 1, J)."""
    a = np.broadcast_to(np.asarray(a_max, dtype=float), dp.shape)
    out = np.empty(len(dp))
    for i in range(len(dp)):

        def ok(x: float, i: int = i) -> bool:
            lo, hi = _interval(dp[i], -a[i] - ddp[i] * x, a[i] - ddp[i] * x)
            return lo <= hi

        if ok(float(x_cap[i])):
            out[i] = x_cap[i]
            continue
        lo, hi = 0.0, float(x_cap[i])
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        out[i] = lo
    return out


def forward_backward(
    dp: np.ndarray, ddp: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, x_max: np.ndarray | None = None
) -> PassResult:
    """The fastest rest-to-rest profile (module doc) for path derivatives ``dp``, ``ddp`` (N + 1, J) with
    respect to s, and limits ``v_max``, ``a_max`` (J,) (or (N + 1, J) for limits that vary along s).
    ``x_max``: the admissible speeds (velocity and acceleration bounds) when the caller has them."""
    dp, ddp = np.asarray(dp, dtype=float), np.asarray(ddp, dtype=float)
    if dp.ndim != 2 or dp.shape != ddp.shape or len(dp) < 2:
        raise InvalidInput(f"path derivatives must be two equal (N + 1, J) arrays with N >= 1, got {dp.shape}")
    n = len(dp) - 1
    v = np.broadcast_to(np.asarray(v_max, dtype=float), dp.shape)
    a = np.broadcast_to(np.asarray(a_max, dtype=float), dp.shape)
    if np.any(v <= 0) or np.any(a <= 0):
        raise InvalidInput("velocity and acceleration limits must be > 0")
    ds = 1.0 / n
    k = 1.0 / (2.0 * ds)
    x_max = acceleration_bound(dp, ddp, a, velocity_bound(dp, v)) if x_max is None else np.array(x_max, dtype=float)
    x_max[[0, -1]] = 0.0
    back = np.zeros(n + 1)
    for i in range(n - 1, -1, -1):  # x_i such that braking to back[i+1] meets the limits at knots i, i+1
        x1 = back[i + 1]
        # knot i:   -a <= dp_i k (x1 - x) + ddp_i x <= a   ->  (ddp_i - k dp_i) x in [-a - k dp_i x1, a - k dp_i x1]
        lo0, hi0 = _interval(ddp[i] - k * dp[i], -a[i] - k * dp[i] * x1, a[i] - k * dp[i] * x1)
        # knot i+1: -a <= dp_{i+1} k (x1 - x) + ddp_{i+1} x1 <= a  ->  (-k dp_{i+1}) x in [...]
        c1 = -a[i + 1] - k * dp[i + 1] * x1 - ddp[i + 1] * x1
        d1 = a[i + 1] - k * dp[i + 1] * x1 - ddp[i + 1] * x1
        lo1, hi1 = _interval(-k * dp[i + 1], c1, d1)
        hi = min(hi0, hi1, float(x_max[i]))
        back[i] = max(hi, 0.0) if hi >= max(lo0, lo1, 0.0) else min(float(x_max[i]), x1)
    x = np.zeros(n + 1)
    stuck = 0
    for i in range(n):  # x_{i+1} reachable from x_i within the limits at knots i, i+1, below the backward profile
        x0 = x[i]
        lo0, hi0 = _interval(k * dp[i], -a[i] - ddp[i] * x0 + k * dp[i] * x0, a[i] - ddp[i] * x0 + k * dp[i] * x0)
        lo1, hi1 = _interval(k * dp[i + 1] + ddp[i + 1], -a[i + 1] + k * dp[i + 1] * x0, a[i + 1] + k * dp[i + 1] * x0)
        lo, hi = max(lo0, lo1, 0.0), min(hi0, hi1, float(back[i + 1]))
        if hi >= lo:
            x[i + 1] = hi
        else:
            stuck += 1
            x[i + 1] = max(min(float(back[i + 1]), x0), 0.0)
    x[-1] = 0.0
    return PassResult(x, stuck)
