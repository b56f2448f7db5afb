"""Joint motion limits for trajectories, per robot: position and speed from the robot's profile; acceleration
and jerk are not in any of the robots' specifications and are assumptions stated here.

``a_max = 2 * v_max`` per second (0.5 s from rest to full speed) and ``j_max = 10 * a_max`` per second, the
same rule for every robot. YuMi (ABB's axis speeds): 360 deg/s^2 on axes 1, 2, 7, 3, 800 deg/s^2 on 4, 5, 6.
InMoov (``models/inmoov/README.md``: 1.0 rad/s waist/shoulder/elbow, 3.0 rad/s wrist/head/face/fingers,
themselves assumptions): 2 and 6 rad/s^2. NAO (its URDF's velocities, 4.2-24.6 rad/s): 8.3-49 rad/s^2.
Change them in one place: :func:`motion_limits` (YuMi's are :data:`YUMI_LIMITS`, unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD, URDF_JOINT_NAMES

#: Acceleration limit = this x the velocity limit (per second); jerk limit = ``JERK_PER_ACCEL`` x that.
ACCEL_PER_VELOCITY_S = 2.0
JERK_PER_ACCEL_S = 10.0


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """(n,) arrays in ``joint_names`` order: ``lower_rad``/``upper_rad``, ``v_max_rad_s``, ``a_max_rad_s2``,
    ``j_max_rad_s3`` (all > 0 except the position range); ``robot`` names the profile. The defaults are the
    YuMi's 14 joints, canonical order."""

    lower_rad: np.ndarray = field(default_factory=lambda: LOWER_RAD.copy())
    upper_rad: np.ndarray = field(default_factory=lambda: UPPER_RAD.copy())
    v_max_rad_s: np.ndarray = field(default_factory=lambda: MAX_SPEED_RAD_S.copy())
    a_max_rad_s2: np.ndarray = field(default_factory=lambda: ACCEL_PER_VELOCITY_S * MAX_SPEED_RAD_S)
    j_max_rad_s3: np.ndarray = field(default_factory=lambda: ACCEL_PER_VELOCITY_S * JERK_PER_ACCEL_S * MAX_SPEED_RAD_S)
    robot: str = "yumi"
    joint_names: tuple[str, ...] = URDF_JOINT_NAMES

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for name in ("lower_rad", "upper_rad", "v_max_rad_s", "a_max_rad_s2", "j_max_rad_s3"):
            try:
                value = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (n,))
            except ValueError:
                raise InvalidInput(f"MotionLimits.{name} must be {n} numbers (one per {self.robot} joint)") from None
            if not np.all(np.isfinite(value)):
                raise InvalidInput(f"MotionLimits.{name} must be {n} finite numbers")
            object.__setattr__(self, name, _frozen(value))
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        if np.any(self.lower_rad >= self.upper_rad):
            raise InvalidInput("MotionLimits: every lower limit must be below its upper limit")
        if np.any(self.v_max_rad_s <= 0) or np.any(self.a_max_rad_s2 <= 0) or np.any(self.j_max_rad_s3 <= 0):
            raise InvalidInput("MotionLimits: velocity, acceleration and jerk limits must be > 0")

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def scaled(self, fraction: float) -> MotionLimits:
        """The same range with speed, acceleration and jerk limits times ``fraction`` (0, 1]."""
        if not 0 < fraction <= 1:
            raise InvalidInput(f"limit fraction must be in (0, 1], got {fraction}")
        return MotionLimits(
            self.lower_rad, self.upper_rad, self.v_max_rad_s * fraction, self.a_max_rad_s2 * fraction,
            self.j_max_rad_s3 * fraction, self.robot, self.joint_names,
        )  # fmt: skip

    def violations(self, q_rad: np.ndarray, tol_rad: float = 1e-9) -> np.ndarray:
        """Indices of the joints of ``q_rad`` (n,) outside the position range (or non-finite)."""
        q = np.asarray(q_rad, dtype=float)
        bad = ~np.isfinite(q) | (q < self.lower_rad - tol_rad) | (q > self.upper_rad + tol_rad)
        return np.nonzero(bad)[0]


YUMI_LIMITS = MotionLimits()


@cache
def motion_limits(robot: str) -> MotionLimits:
    """The motion limits of a robot profile (``yumi``, ``inmoov``, ``nao``; docs/robots.md)."""
    if robot == "yumi":
        return YUMI_LIMITS
    from pose2robot.robots import get_profile

    p = get_profile(robot)
    v = np.asarray(p.velocity_rad_s, dtype=float)
    a = ACCEL_PER_VELOCITY_S * v
    return MotionLimits(p.lower_rad, p.upper_rad, v, a, JERK_PER_ACCEL_S * a, p.name, tuple(p.joint_names))
