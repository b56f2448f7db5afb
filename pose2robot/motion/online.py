"""Online velocity/acceleration/jerk-limited motion toward a moving target: the one adapter around ``ruckig``.

Each control cycle of ``dt_s`` the newest target (position, and the target's own velocity estimated from
the last two targets, clipped to 90 % of the limit) goes to Ruckig, which plans the time-optimal jerk-limited
motion from the current state and returns the state one cycle ahead; that position is what the PLC gets.
Ruckig (Berscheid & Kröger, RSS 2021) is the standard library for this, computes a cycle in ~10-50 us and
keeps every command within the position range and the velocity/acceleration/jerk limits.
"""

from __future__ import annotations

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError, Synchronization

from pose2robot.errors import InvalidInput
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits

#: Targets are kept this far inside the position range (2 deg): room to brake under the jerk limit.
MARGIN_RAD = np.deg2rad(2.0)


class OnlineLimiter:
    """State (q, v, a) of the commanded motion, advanced one cycle per :meth:`step`."""

    def __init__(self, q_start_rad: np.ndarray, dt_s: float, limits: MotionLimits = YUMI_LIMITS) -> None:
        if not dt_s > 0:
            raise InvalidInput(f"control cycle must be > 0 s, got {dt_s}")
        q0 = np.asarray(q_start_rad, dtype=float)
        if q0.shape != (14,):
            raise InvalidInput(f"start pose must be (14,), got {q0.shape}")
        self.dt_s, self.limits = dt_s, limits
        self._otg = Ruckig(14, dt_s)
        self._in, self._out = InputParameter(14), OutputParameter(14)
        self._in.current_position = q0.tolist()
        self._in.current_velocity = [0.0] * 14
        self._in.current_acceleration = [0.0] * 14
        self._in.max_velocity = limits.v_max_rad_s.tolist()
        self._in.max_acceleration = limits.a_max_rad_s2.tolist()
        self._in.max_jerk = limits.j_max_rad_s3.tolist()
        self._in.max_position = limits.upper_rad.tolist()
        self._in.min_position = limits.lower_rad.tolist()
        self._last_target: np.ndarray | None = None
        self.position_clips = 0  #: cycles whose planned position had to be clipped into the range
        self.unsynchronised = 0  #: cycles Ruckig could not synchronise (planned per axis instead)

    @property
    def q_rad(self) -> np.ndarray:
        return np.array(self._in.current_position)

    def step(self, q_target_rad: np.ndarray) -> np.ndarray:
        """Command (14,) rad for the next cycle toward ``q_target_rad`` (clipped into the range)."""
        lim = self.limits
        target = np.clip(np.asarray(q_target_rad, dtype=float), lim.lower_rad + MARGIN_RAD, lim.upper_rad - MARGIN_RAD)
        v_target = np.zeros(14) if self._last_target is None else (target - self._last_target) / self.dt_s
        # Ruckig's community edition does not enforce position limits. Each cycle the speed allowed toward a
        # limit shrinks with the room left, sqrt(a_max * room) (half the braking room v^2 / (2 a_max), the
        # rest covers the jerk limit), so the motion brakes before the limit instead of overshooting it.
        # The room is counted from where the motion will be one cycle later at its current speed.
        q_now = np.array(self._in.current_position) + np.array(self._in.current_velocity) * self.dt_s
        up = np.minimum(lim.v_max_rad_s, np.sqrt(lim.a_max_rad_s2 * np.maximum(lim.upper_rad - q_now, 0.0)))
        down = np.minimum(lim.v_max_rad_s, np.sqrt(lim.a_max_rad_s2 * np.maximum(q_now - lim.lower_rad, 0.0)))
        self._in.max_velocity = np.maximum(up, 1e-6).tolist()
        self._in.min_velocity = (-np.maximum(down, 1e-6)).tolist()
        v_up = np.minimum(0.9 * up, np.sqrt(lim.a_max_rad_s2 * np.maximum(lim.upper_rad - target, 0.0)))
        v_down = np.minimum(0.9 * down, np.sqrt(lim.a_max_rad_s2 * np.maximum(target - lim.lower_rad, 0.0)))
        self._last_target = target
        self._in.target_position = target.tolist()
        self._in.target_velocity = np.clip(v_target, -v_down, v_up).tolist()
        try:
            result = self._otg.update(self._in, self._out)
        except RuckigError:
            # Ruckig 0.19 can fail to time-synchronise the axes from some states (seen bringing the robot to
            # a trajectory start: "error in step 2 ... for t sync"); each axis on its own is still planned
            # within its limits, so this cycle is planned unsynchronised (counted), then synchronised again
            self.unsynchronised += 1
            self._in.synchronization = Synchronization.No
            try:
                result = self._otg.update(self._in, self._out)
            except RuckigError as exc:
                raise InvalidInput(f"ruckig could not plan toward the target: {str(exc).strip()[:200]}") from None
            finally:
                self._in.synchronization = Synchronization.Time
        if result not in (Result.Working, Result.Finished):
            raise InvalidInput(f"ruckig could not plan toward the target ({result}); limits or target invalid")
        self._out.pass_to_input(self._in)
        q = np.array(self._out.new_position)
        q_safe = np.clip(q, self.limits.lower_rad, self.limits.upper_rad)
        if np.any(q_safe != q):  # the last guard: never command outside the range; counted, not hidden
            self.position_clips += 1
            self._in.current_position = q_safe.tolist()
            self._in.current_velocity = np.where(q_safe != q, 0.0, self._out.new_velocity).tolist()
        return q_safe
