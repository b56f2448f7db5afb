"""A simulated YuMi for the PLC emulator: moves toward the latched target at ABB's maximum axis speeds.

Motion is synchronised joint interpolation (like ABB's MoveAbsJ): every axis travels on the straight
joint-space line to the target and all arrive together; the axis that needs longest at its speed limit
``MAX_SPEED_RAD_S`` x ``speed_scale`` sets the duration. No acceleration phase: a controlled stop is
immediate.
"""

from __future__ import annotations

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD


class SimulatedYumi:
    """Joint positions ``q_rad`` (14,) rad, advanced by :meth:`step`."""

    def __init__(self, q_initial_rad: np.ndarray | None = None, speed_scale: float = 1.0) -> None:
        q = np.zeros(14) if q_initial_rad is None else np.array(q_initial_rad, dtype=float)
        if q.shape != (14,) or not np.all(np.isfinite(q)) or np.any(q < LOWER_RAD) or np.any(q > UPPER_RAD):
            raise InvalidInput(f"initial pose must be 14 finite radians inside ABB's limits, got {q}")
        if not 0 < speed_scale <= 1:
            raise InvalidInput(f"speed_scale must be in (0, 1], got {speed_scale}")
        self._q = q
        self.speed_rad_s = MAX_SPEED_RAD_S * speed_scale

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
