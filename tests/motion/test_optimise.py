"""Execution time and the optimisers: limits kept, the TOPP bound below the others."""

from __future__ import annotations

import numpy as np

from pose2robot.motion.demo import Demonstration
from pose2robot.motion.execution import execute
from pose2robot.motion.limits import YUMI_LIMITS
from pose2robot.motion.optimise import TimeScaling, algorithm1, ours, path_points, run_taught
from pose2robot.motion.path_timing import forward_backward
from pose2robot.motion.timefn import fit_time_function
from pose2robot.motion.topp import time_optimal


def _slow_demo() -> Demonstration:
    t = np.linspace(0.0, 4.0, 121)
    s = 0.5 * (1 - np.cos(np.pi * t / 4.0))
    q = np.zeros((len(t), 14))
    q[:, 0] = 1.2 * s
    q[:, 1] = -0.8 * s**2
    q[:, 8] = -0.5 * np.sin(np.pi * s)
    return Demonstration(t, q)


def test_execution_of_a_slow_feasible_reference_follows_the_path() -> None:
    tf, _ = fit_time_function(_slow_demo())
    _, ex = run_taught(tf)
    assert ex.feasible(0.05)[0] and ex.limit_hits[0] == 0
    assert 3.0 < ex.time_s[0] <= 4.0 + 1e-9


def test_too_fast_reference_leaves_the_path_or_hits_limits() -> None:
    t = np.arange(0, 0.3, 0.004)
    q = np.zeros((1, len(t), 14))
    q[0, :, 0] = 2.0 * t / 0.3  # 6.7 rad/s, twice the speed limit
    ex = execute(q, q[0][:: len(t) // 50])
    assert ex.limit_hits[0] > 0


def test_optimisers_keep_the_limits_and_the_bound_holds() -> None:
    tf, _ = fit_time_function(_slow_demo())
    _, taught = run_taught(tf)
    t0 = float(taught.time_s[0])
    b = ours(tf, t0, budget=60, segments=60)
    a = algorithm1(tf, t0, outer=2, inner=5)
    c = time_optimal(tf, 0.004)
    assert b.evaluations <= 60 and a.evaluations == 10
    assert b.best_time_s < t0 and not b.kept_taught
    assert b.q_ref is not None
    # the execution is done within the path tolerance of the end pose, so it may end a little before the
    # reference does; the reference itself traverses the whole path and cannot beat the time-optimal one
    moving = np.nonzero(np.max(np.abs(b.q_ref - b.q_ref[-1]), axis=1) > 1e-6)[0]
    assert (moving[-1] + 1) * 0.004 >= 0.98 * c.duration_s
    for q in (b.q_ref, c.q_ref):
        assert np.all(q >= YUMI_LIMITS.lower_rad) and np.all(q <= YUMI_LIMITS.upper_rad)
    v = np.diff(b.q_ref, axis=0) / 0.004
    assert np.all(np.abs(v) <= YUMI_LIMITS.v_max_rad_s * 1.001)
    ex = execute(b.q_ref[None], path_points(tf, 200))
    assert ex.feasible(0.05)[0] and ex.limit_hits[0] == 0


def test_forward_backward_pass_meets_the_limits_at_the_knots() -> None:
    """The pass's profile, rest to rest, within the velocity and acceleration limits at both ends of every
    segment, and no slower than needed: somewhere a limit is active."""
    tf, _ = fit_time_function(_slow_demo())
    scaling = TimeScaling(tf, 80, 0.004)
    s = scaling.s_knots
    dp, ddp = scaling.path(s, 1), scaling.path(s, 2)
    res = forward_backward(dp, ddp, YUMI_LIMITS.v_max_rad_s, YUMI_LIMITS.a_max_rad_s2)
    x = res.x
    assert x[0] == 0.0 and x[-1] == 0.0 and np.all(x >= 0)
    u = (x[1:] - x[:-1]) * 80 / 2
    ratio_a = [
        np.abs(dp[i] * u[:, None] + ddp[i] * x[i, None]) / YUMI_LIMITS.a_max_rad_s2
        for i in (slice(0, -1), slice(1, None))
    ]
    assert max(float(r.max()) for r in ratio_a) <= 1.0 + 1e-9
    ratio_v = np.abs(dp) * np.sqrt(x)[:, None] / YUMI_LIMITS.v_max_rad_s
    assert ratio_v.max() <= 1.0 + 1e-9
    assert max(float(r.max()) for r in ratio_a) > 0.99 or ratio_v.max() > 0.99


def _bang_bang_demo() -> Demonstration:
    """Joint 1 rest to rest at the acceleration limit the whole way (accelerate, then brake): no timing
    along this path that respects the limits everywhere is faster."""
    a = float(YUMI_LIMITS.a_max_rad_s2[0])
    t = np.linspace(0.0, 0.9, 121)
    h = 0.45
    q = np.zeros((len(t), 14))
    q[:, 0] = np.where(t <= h, 0.5 * a * t**2, 0.5 * a * h**2 + a * h * (t - h) - 0.5 * a * (t - h) ** 2) - 0.6
    return Demonstration(t, q)


def test_ours_keeps_the_taught_timing_when_it_cannot_beat_it() -> None:
    """A demonstration already at the limits: (b) returns the taught reference, never a slower one, and
    says so (before the fix it returned 0.864 s for a taught 0.732 s)."""
    tf, _ = fit_time_function(_bang_bang_demo())
    q_taught, taught = run_taught(tf)
    t0 = float(taught.time_s[0])
    b = ours(tf, t0, budget=40, segments=60)
    assert b.evaluations <= 40
    assert b.best_time_s <= t0 and b.kept_taught
    assert b.q_ref is not None and np.array_equal(b.q_ref, q_taught)
    assert b.execution is not None and float(b.execution.time_s[0]) == t0
