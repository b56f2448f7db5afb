"""Joint motion limits of the YuMi for trajectories: position and speed are ABB's (``twins/yumi/joints``);
acceleration and jerk are not in ABB's product specification and are assumptions stated here.

``a_max = 2 * v_max`` per second (0.5 s from rest to full speed: 360 deg/s^2 on axes 1, 2, 7, 3, 800 deg/s^2
on 4, 5, 6) and ``j_max = 10 * a_max`` per second. Change them in one place: :data:`YUMI_LIMITS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """(14,) arrays, canonical joint order: ``lower_rad``/``upper_rad``, ``v_max_rad_s``, ``a_max_rad_s2``,
    ``j_max_rad_s3`` (all > 0 except the position range)."""

    lower_rad: np.ndarray = field(default_factory=lambda: LOWER_RAD.copy())
    upper_rad: np.ndarray = field(default_factory=lambda: UPPER_RAD.copy())
    v_max_rad_s: np.ndarray = field(default_factory=lambda: MAX_SPEED_RAD_S.copy())
    a_max_rad_s2: np.ndarray = field(default_factory=lambda: 2.0 * MAX_SPEED_RAD_S)
    j_max_rad_s3: np.ndarray = field(default_factory=lambda: 20.0 * MAX_SPEED_RAD_S)

    def __post_init__(self) -> None:
        for name in ("lower_rad", "upper_rad", "v_max_rad_s", "a_max_rad_s2", "j_max_rad_s3"):
            value = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (14,))
            if not np.all(np.isfinite(value)):
                raise InvalidInput(f"MotionLimits.{name} must be 14 finite numbers")
            object.__setattr__(self, name, _frozen(value))
        if np.any(self.lower_rad >= self.upper_rad):
            raise InvalidInput("MotionLimits: every lower limit must be below its upper limit")
        if np.any(self.v_max_rad_s <= 0) or np.any(self.a_max_rad_s2 <= 0) or np.any(self.j_max_rad_s3 <= 0):
            raise InvalidInput("MotionLimits: velocity, acceleration and jerk limits must be > 0")

    def scaled(self, fraction: float) -> MotionLimits:
        """The same range with speed, acceleration and jerk limits times ``fraction`` (0, 1]."""
        if not 0 < fraction <= 1:
            raise InvalidInput(f"limit fraction must be in (0, 1], got {fraction}")
        return MotionLimits(
            self.lower_rad, self.upper_rad, self.v_max_rad_s * fraction, self.a_max_rad_s2 * fraction,
            self.j_max_rad_s3 * fraction,
        )  # fmt: skip


YUMI_LIMITS = MotionLimits()
