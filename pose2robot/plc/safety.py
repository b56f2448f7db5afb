"""Target checks shared by the PC (before anything is written) and the PLC (before anything is latched).

Both ends apply the same rules, in this order, to the float32 value that travels in the registers:
finite, inside ABB's axis range (``LOWER_RAD``/``UPPER_RAD`` ± ``limit_tol_rad``), and at most
``step_limit_rad`` away from the actual position on every axis.

Default step limit: 30° on every axis. A single command can then move an axis at most 30°, less than the
slowest axes (180°/s) travel in the 200 ms the watchdog waits before it holds (36°), so a PC that dies right
after a bad-but-in-range command cannot drive the robot further than the watchdog would anyway. Far moves
are split by the client into a stream of commands (``PlcClient.move_to``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.errors import InvalidInput, JointLimitError
from pose2robot.plc.registers import FaultCode
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, YumiJoint


def _default_step_limit() -> np.ndarray:
    return np.full(len(YumiJoint), np.deg2rad(30.0))


@dataclass(frozen=True)
class SafetyConfig:
    """Timing and motion limits both ends agree on (docs/plc.md, "Timing and limits").

    ``step_limit_rad``: (14,) max |target - actual| per command, rad (a scalar is broadcast).
    ``watchdog_hold_s``: PC heartbeat age after which the PLC holds position.
    ``watchdog_fault_s``: PC heartbeat age after which the PLC stops and latches WATCHDOG_TIMEOUT.
    ``at_target_tol_rad``: every axis within this of the target sets AT_TARGET.
    ``limit_tol_rad``: slack on the axis range, covers float32 rounding of a value exactly at a limit.
    """

    step_limit_rad: np.ndarray = field(default_factory=_default_step_limit)
    watchdog_hold_s: float = 0.2
    watchdog_fault_s: float = 1.0
    at_target_tol_rad: float = 1e-3
    limit_tol_rad: float = 1e-6

    def __post_init__(self) -> None:
        step = np.broadcast_to(np.asarray(self.step_limit_rad, dtype=float), (len(YumiJoint),)).copy()
        if not np.all(np.isfinite(step)) or np.any(step <= 0):
            raise InvalidInput(f"step_limit_rad must be positive and finite on all 14 axes, got {step}")
        step.setflags(write=False)
        object.__setattr__(self, "step_limit_rad", step)
        if not 0 < self.watchdog_hold_s < self.watchdog_fault_s:
            raise InvalidInput(
                f"need 0 < watchdog_hold_s < watchdog_fault_s, got {self.watchdog_hold_s}, {self.watchdog_fault_s}"
            )
        if self.at_target_tol_rad <= 0 or self.limit_tol_rad < 0:
            raise InvalidInput("at_target_tol_rad must be > 0 and limit_tol_rad >= 0")


@dataclass(frozen=True)
class Rejection:
    """Why a target set is refused: the fault code the PLC reports, the first offending joint, a message,
    and the numbers: the target ``value_rad`` and the interval [``lower_rad``, ``upper_rad``] it had to lie
    in (the axis range, or actual ± step limit for STEP_TOO_LARGE; NaN bounds for a non-finite target)."""

    code: FaultCode
    joint: YumiJoint | None
    message: str
    value_rad: float = float("nan")
    lower_rad: float = float("nan")
    upper_rad: float = float("nan")

    def error(self, context: str) -> InvalidInput:
        """The PC-side exception: JointLimitError (with fields) for a range or step violation, InvalidInput
        for a non-finite target."""
        if self.joint is None or self.code == FaultCode.NON_FINITE_TARGET:
            return InvalidInput(f"{context}: {self.message}")
        quantity = "step" if self.code == FaultCode.STEP_TOO_LARGE else "angle"
        return JointLimitError(
            self.joint.urdf_name,
            self.value_rad,
            self.lower_rad,
            self.upper_rad,
            quantity=quantity,
            text=self.message,
            context=context,
        )


def check_target(q_target_rad: ArrayLike, q_actual_rad: ArrayLike | None, cfg: SafetyConfig) -> Rejection | None:
    """First rule a (14,) target breaks, or None. ``q_actual_rad=None`` skips the step check."""
    q = np.asarray(q_target_rad, dtype=float)
    bad = np.flatnonzero(~np.isfinite(q))
    if bad.size:
        j = YumiJoint(int(bad[0]))
        return Rejection(
            FaultCode.NON_FINITE_TARGET,
            j,
            f"{j.urdf_name} is {q[j]} (must be a finite number of radians)",
            float(q[j]),
        )
    outside = np.flatnonzero((q < LOWER_RAD - cfg.limit_tol_rad) | (q > UPPER_RAD + cfg.limit_tol_rad))
    if outside.size:
        j = YumiJoint(int(outside[0]))
        return Rejection(
            FaultCode.TARGET_OUT_OF_LIMITS,
            j,
            f"{j.urdf_name} = {q[j]:.6f} rad ({np.rad2deg(q[j]):.2f}°) is outside "
            f"[{LOWER_RAD[j]:.6f}, {UPPER_RAD[j]:.6f}] rad",
            float(q[j]),
            float(LOWER_RAD[j]),
            float(UPPER_RAD[j]),
        )
    if q_actual_rad is not None:
        q_actual = np.asarray(q_actual_rad, dtype=float)
        step = np.abs(q - q_actual)
        big = np.flatnonzero(step > cfg.step_limit_rad)
        if big.size:
            j = YumiJoint(int(big[0]))
            return Rejection(
                FaultCode.STEP_TOO_LARGE,
                j,
                f"{j.urdf_name} would move {np.rad2deg(step[j]):.2f}° in one command "
                f"(step limit {np.rad2deg(cfg.step_limit_rad[j]):.2f}°; split the move: PlcClient.move_to)",
                float(q[j]),
                float(q_actual[j] - cfg.step_limit_rad[j]),
                float(q_actual[j] + cfg.step_limit_rad[j]),
            )
    return None


def step_toward(q_from_rad: ArrayLike, q_to_rad: ArrayLike, cfg: SafetyConfig, fraction: float = 0.9) -> np.ndarray:
    """Point on the joint-space line from ``q_from`` to ``q_to`` whose largest per-axis step is at most
    ``fraction`` × the step limit (``q_to`` itself if it is already that close). Shapes (14,), rad."""
    q_from = np.asarray(q_from_rad, dtype=float)
    d = np.asarray(q_to_rad, dtype=float) - q_from
    ratio = np.max(np.abs(d) / (fraction * cfg.step_limit_rad))
    return q_from + d / ratio if ratio > 1.0 else np.array(q_to_rad, dtype=float)
