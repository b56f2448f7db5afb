"""Robot axis limits, checked one way for every robot (YuMi, NAO, InMoov).

A joint vector ``q_rad`` (n,) is checked against sorted intervals ``[lower_rad, upper_rad]`` (n,) with a
tolerance ``tol_rad``. :func:`describe_violations` gives one phrase per problem (wrong shape, non-finite
value, value out of range) for messages; :func:`range_violations` gives the out-of-range ones as
:class:`~pose2robot.errors.LimitViolation` fields; :func:`check_axis_limits` raises the matching error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pose2robot.errors import InvalidInput, JointLimitError, LimitViolation


def _violation_text(name: str, v: float, lo: float, hi: float) -> str:
    value = f"{v:.6f} rad ({math.degrees(v):.2f}°)" if abs(v) < 1e6 else f"{v:.6g} rad"  # no 300-digit numbers
    return f"{name} = {value} is outside [{lo:.6f}, {hi:.6f}] rad ([{np.rad2deg(lo):.1f}°, {np.rad2deg(hi):.1f}°])"


def range_violations(
    names: Sequence[str], q_rad: np.ndarray, lower_rad: np.ndarray, upper_rad: np.ndarray, tol_rad: float = 0.0
) -> list[LimitViolation]:
    """Every finite joint of ``q_rad`` outside its interval, as fields (non-finite values are skipped)."""
    q = np.asarray(q_rad, dtype=float)
    out = []
    bounds = zip(np.asarray(lower_rad).tolist(), np.asarray(upper_rad).tolist(), strict=True)
    for name, v, (lo, hi) in zip(names, q.tolist(), bounds, strict=True):
        if np.isfinite(v) and (v < lo - tol_rad or v > hi + tol_rad):
            out.append(LimitViolation(name, v, lo, hi, "rad", "angle", _violation_text(name, v, lo, hi)))
    return out


def describe_violations(
    names: Sequence[str],
    q_rad: np.ndarray,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
    tol_rad: float = 0.0,
    robot: str = "",
) -> list[str]:
    """One phrase per problem of ``q_rad``: wrong shape, non-finite value, value out of range (empty if none)."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (len(names),):
        what = f"{robot} joint values" if robot else "joint values"
        return [f"expected {len(names)} {what} in order {list(names)}, got shape {q.shape}"]
    if np.all(q >= lower_rad - tol_rad) and np.all(q <= upper_rad + tol_rad):  # fast path (NaN fails it)
        return []
    out_of_range = {v.joint: str(v) for v in range_violations(names, q, lower_rad, upper_rad, tol_rad)}
    problems = []
    for name, v in zip(names, q.tolist(), strict=True):
        if not np.isfinite(v):
            problems.append(f"{name} is {v} (must be a finite number of radians)")
        elif name in out_of_range:
            problems.append(out_of_range[name])
    return problems


def check_axis_limits(
    names: Sequence[str],
    q_rad: np.ndarray,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
    tol_rad: float,
    context: str,
) -> None:
    """Raise for a vector a robot must not receive: :class:`InvalidInput` if the shape is wrong or a value is
    non-finite, :class:`JointLimitError` (fields of the first joint, every violation listed) if out of range.
    ``context`` starts the message, e.g. "refusing to send joint targets"."""
    problems = describe_violations(names, q_rad, lower_rad, upper_rad, tol_rad)
    if not problems:
        return
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (len(names),) or not np.all(np.isfinite(q)):
        raise InvalidInput(f"{context}: " + "; ".join(problems))
    raise JointLimitError.of(range_violations(names, q, lower_rad, upper_rad, tol_rad), context)
