"""A simulated YuMi for the PLC emulator: moves toward the latched target at ABB's maximum axis speeds.

Motion is synchronised joint interpolation (like ABB's MoveAbsJ): every axis travels on the straight
joint-space line to the target and all arrive together; the axis that needs longest at its speed limit
``MAX_SPEED_RAD_S`` x ``speed_scale`` sets the duration. ``speed_scale`` is the speed override (0.001..1,
the PLC publishes it in IR32) and may change at any time, as an operator turns the override. No
acceleration phase: a controlled stop is immediate.
"""

from __future__ import annotations

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD

#: The slowest override the PLC can publish in IR32 (0.1 %).
MIN_SPEED_SCALE = 0.001


class SimulatedYumi:
    """Joint positions ``q_rad`` (14,) rad, advanced by :meth:`step`."""

    def __init__(self, q_initial_rad: np.ndarray | None = None, speed_scale: float = 1.0) -> None:
        q = np.zeros(14) if q_initial_rad is None else np.array(q_initial_rad, dtype=float)
        if q.shape != (14,) or not np.all(np.isfinite(q)) or np.any(q < LOWER_RAD) or np.any(q > UPPER_RAD):
            raise InvalidInput(f"initial pose must be 14 finite radians inside ABB's limits, got {q}")
        self._q = q
        self.speed_scale = speed_scale

    @property
    def speed_scale(self) -> float:
        """Fraction of ABB's maximum axis speeds the robot moves at (the speed override)."""
        return self._speed_scale

    @speed_scale.setter
    def speed_scale(self, value: float) -> None:
        if not MIN_SPEED_SCALE <= value <= 1:
            raise InvalidInput(f"speed_scale must be in [{MIN_SPEED_SCALE}, 1] (0.1 % .. 100 %), got {value}")
        self._speed_scale = float(value)

    @property
    def speed_rad_s(self) -> np.ndarray:
        """(14,) axis speed limits at the current override, rad/s."""
        return MAX_SPEED_RAD_S * self._speed_scale

    @property
    def q_rad(self) -> np.ndarray:
        return self._q.copy()

    def step(self, q_target_rad: np.ndarray | None, dt_s: float) -> bool:
        """Advance ``dt_s`` seconds toward ``q_target_rad`` (None = stand still); return True if it moved."""
        if q_target_rad is None or dt_s <= 0:
            return False
        d = np.asarray(q_target_rad, dtype=float) - self._q
        duration_s = float(np.max(np.abs(d) / self.speed_rad_s))
        if duration_s == 0.0:
            return False
        if duration_s <= dt_s:
            self._q = np.array(q_target_rad, dtype=float)
        else:
            self._q = self._q + d * (dt_s / duration_s)
        return True
