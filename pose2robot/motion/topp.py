"""(c) The physical lower bound: time-optimal path parameterisation of the taught path with ``toppra``.

The same path P(s) as the optimisers (``optimise.TimeScaling.path``), the same joint velocity and
acceleration limits, rest to rest; TOPP-RA (Pham & Pham, IEEE T-RO 2018) on ``gridpoints`` points gives the
minimum traversal time. No trajectory that follows this path under these limits can be faster (up to the
grid's discretisation), so it bounds (a) and (b) from below.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import Pose2RobotError
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits
from pose2robot.motion.timefn import TimeFunction


@dataclass(frozen=True, eq=False)
class ToppResult:
    duration_s: float
    q_ref: np.ndarray  # (K, 14) sampled every dt_s


def time_optimal(
    tf: TimeFunction, dt_s: float, limits: MotionLimits = YUMI_LIMITS, gridpoints: int = 400
) -> ToppResult:
    import toppra
    import toppra.algorithm
    import toppra.constraint

    s = np.linspace(0.0, 1.0, gridpoints)
    waypoints = tf(tf.t0_s + s * tf.duration_s)
    path = toppra.SplineInterpolator(s, waypoints)
    v = toppra.constraint.JointVelocityConstraint(np.stack([-limits.v_max_rad_s, limits.v_max_rad_s], axis=1))
    a = toppra.constraint.JointAccelerationConstraint(np.stack([-limits.a_max_rad_s2, limits.a_max_rad_s2], axis=1))
    algo = toppra.algorithm.TOPPRA([v, a], path, gridpoints=s, parametrizer="ParametrizeConstAccel")
    traj = algo.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise Pose2RobotError("toppra found no feasible time parameterisation of the path")
    t = np.append(np.arange(0.0, traj.duration, dt_s), traj.duration)
    return ToppResult(float(traj.duration), np.asarray(traj(t)))
