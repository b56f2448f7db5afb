"""Online velocity/acceleration/jerk-limited motion toward a moving target: the one adapter around ``ruckig``.

Each control cycle of ``dt_s`` the newest target (position, and the target's own velocity estimated from
the last two targets, clipped to 90 % of the limit) goes to Ruckig, which plans the time-optimal jerk-limited
motion from the current state and returns the state one cycle ahead; that position is what the robot gets.
Ruckig (Berscheid & Kröger, RSS 2021) is the standard library for this, computes a cycle in ~10-50 us and
keeps every command within the position range and the velocity/acceleration/jerk limits.
"""

from __future__ import annotations

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError, Synchronization

from pose2robot.errors import InvalidInput
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits

#: Targets are kept this far inside the position range (2 deg, at most a quarter of a joint's range): room
#: to brake under the jerk limit.
MARGIN_RAD = np.deg2rad(2.0)


class OnlineLimiter:
    """State (q, v, a) of the commanded motion, advanced one cycle per :meth:`step`."""

    def __init__(self, q_start_rad: np.ndarray, dt_s: float, limits: MotionLimits = YUMI_LIMITS) -> None:
        if not dt_s > 0:
            raise InvalidInput(f"control cycle must be > 0 s, got {dt_s}")
        q0 = np.asarray(q_start_rad, dtype=float)
        n = limits.n_joints
        if q0.shape != (n,):
            raise InvalidInput(f"start pose must be ({n},) for the {limits.robot} joints, got {q0.shape}")
        self.dt_s, self.limits = dt_s, limits
        # targets are kept MARGIN_RAD inside the range (at most a quarter of a joint's range)
        margin = np.minimum(MARGIN_RAD, 0.25 * (limits.upper_rad - limits.lower_rad))
        self._target_lo, self._target_hi = limits.lower_rad + margin, limits.upper_rad - margin
        self._otg = Ruckig(n, dt_s)
        self._in, self._out = InputParameter(n), OutputParameter(n)
        self._in.current_position = q0.tolist()
        self._in.current_velocity = [0.0] * n
        self._in.current_acceleration = [0.0] * n
        self._in.max_velocity = limits.v_max_rad_s.tolist()
        self._in.max_acceleration = limits.a_max_rad_s2.tolist()
        self._in.max_jerk = limits.j_max_rad_s3.tolist()
        self._in.max_position = limits.upper_rad.tolist()
        self._in.min_position = limits.lower_rad.tolist()
        self._last_target: np.ndarray | None = None
        self.position_clips = 0  #: cycles whose planned position had to be clipped into the range
        self.unsynchronised = 0  #: cycles Ruckig could not synchronise (planned per axis instead)
        self.rest_targets = 0  #: cycles whose target velocity was unreachable and dropped (see ``_plan``)

    @property
    def q_rad(self) -> np.ndarray:
        return np.array(self._in.current_position)

    def _plan(self) -> Result:
        """One Ruckig update, with fallbacks (each counted): Ruckig 0.19 can fail to time-synchronise the axes
        from some states (seen bringing the robot to a trajectory start: "error in step 2 ... for t sync");
        each axis on its own is still planned within its limits, so that cycle is planned unsynchronised. A
        target velocity that cannot be reached over the distance left without first moving away from the
        target, where a joint's limit leaves no room for that (a slow robot starting on a limit: Ruckig's
        trajectory duration overflows, code -101, which the binding reports as a ValueError), is dropped
        for that cycle: a target at rest is always reachable."""
        attempts = ((Synchronization.Time, False), (Synchronization.No, False), (Synchronization.Time, True),
                    (Synchronization.No, True))  # fmt: skip
        v_target = list(self._in.target_velocity)
        error = ""
        try:
            for sync, at_rest in attempts:
                self._in.synchronization = sync
                if at_rest:
                    self._in.target_velocity = [0.0] * self.limits.n_joints
                try:
                    result = self._otg.update(self._in, self._out)
                except (RuckigError, ValueError) as exc:  # ValueError: a code the binding's Result enum lacks
                    error = str(exc).strip()[:200]
                    continue
                self.unsynchronised += sync == Synchronization.No
                self.rest_targets += at_rest
                return result
        finally:
            self._in.synchronization = Synchronization.Time
            self._in.target_velocity = v_target
        raise InvalidInput(f"ruckig could not plan toward the target: {error}")

    def clip_target(self, q_target_rad: np.ndarray) -> np.ndarray:
        """Where :meth:`step` heads for ``q_target_rad``: clipped :data:`MARGIN_RAD` inside the range."""
        return np.clip(np.asarray(q_target_rad, dtype=float), self._target_lo, self._target_hi)

    def step(self, q_target_rad: np.ndarray) -> np.ndarray:
        """Command (n,) rad for the next cycle toward ``q_target_rad`` (clipped into the range)."""
        lim = self.limits
        target = self.clip_target(q_target_rad)
        v_target = np.zeros(lim.n_joints) if self._last_target is None else (target - self._last_target) / self.dt_s
        # Ruckig's community edition does not enforce position limits. Each cycle the speed allowed toward a
        # limit shrinks with the room left, sqrt(a_max * room) (half the braking room v^2 / (2 a_max), the
        # rest covers the jerk limit), so the motion brakes before the limit instead of overshooting it.
        # The room is counted from where the motion will be one cycle later at its current speed.
        q_now = np.array(self._in.current_position) + np.array(self._in.current_velocity) * self.dt_s
        up = np.minimum(lim.v_max_rad_s, np.sqrt(lim.a_max_rad_s2 * np.maximum(lim.upper_rad - q_now, 0.0)))
        down = np.minimum(lim.v_max_rad_s, np.sqrt(lim.a_max_rad_s2 * np.maximum(q_now - lim.lower_rad, 0.0)))
        # ...but never below the speed the current state inevitably reaches before its acceleration can be
        # brought to zero under the jerk limit (Ruckig refuses such an input): at a limit with a residual
        # acceleration (a start exactly on a limit, as InMoov's home) the limit then holds by the last guard
        v_now, a_now = np.array(self._in.current_velocity), np.array(self._in.current_acceleration)
        v_reach = v_now + a_now * np.abs(a_now) / (2.0 * lim.j_max_rad_s3)
        up = np.minimum(np.maximum(up, v_reach * 1.001), lim.v_max_rad_s)
        down = np.minimum(np.maximum(down, -v_reach * 1.001), lim.v_max_rad_s)
        self._in.max_velocity = np.maximum(up, 1e-6).tolist()
        self._in.min_velocity = (-np.maximum(down, 1e-6)).tolist()
        v_up = np.minimum(0.9 * up, np.sqrt(lim.a_max_rad_s2 * np.maximum(lim.upper_rad - target, 0.0)))
        v_down = np.minimum(0.9 * down, np.sqrt(lim.a_max_rad_s2 * np.maximum(target - lim.lower_rad, 0.0)))
        self._last_target = target
        self._in.target_position = target.tolist()
        self._in.target_velocity = np.clip(v_target, -v_down, v_up).tolist()
        result = self._plan()
        if result not in (Result.Working, Result.Finished):
            raise InvalidInput(f"ruckig could not plan toward the target ({result}); limits or target invalid")
        self._out.pass_to_input(self._in)
        q = np.array(self._out.new_position)
        q_safe = np.clip(q, self.limits.lower_rad, self.limits.upper_rad)
        if np.any(q_safe != q):  # the last guard: never command outside the range; counted, not hidden
            self.position_clips += 1
            self._in.current_position = q_safe.tolist()
            self._in.current_velocity = np.where(q_safe != q, 0.0, self._out.new_velocity).tolist()
            self._in.current_acceleration = np.where(q_safe != q, 0.0, self._out.new_acceleration).tolist()
        return q_safe
