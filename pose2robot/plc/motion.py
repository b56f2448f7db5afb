"""The pieces of a move that need no link: the checked target, the time budget, the cancel hook, the result.

``PlcClient.move_to`` (plc/client.py) is the one move loop; these are its pure parts, shared with the
service (``RobotLink`` checks a target with :func:`checked_targets` before it connects).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.errors import InvalidInput
from pose2robot.plc.registers import PlcState
from pose2robot.plc.safety import SafetyConfig
from pose2robot.twins.yumi.joints import MAX_SPEED_RAD_S, URDF_JOINT_NAMES, check_joint_limits

#: A move's cancel hook: an Event that is set, or a callable that returns True, cancels the move.
CancelHook = threading.Event | Callable[[], bool]
#: Period of the command stream of a move, s (docs/plc.md, "Checks the PLC applies").
STEP_PERIOD_S = 0.01


class MoveBudget(NamedTuple):
    """A move's time budget: monotonic ``deadline``, the ``seconds`` it allows, and the IR32
    ``speed_override`` it was derived from."""

    deadline: float
    seconds: float
    speed_override: int


@dataclass(frozen=True)
class SendResult:
    """Outcome of a delivered command. ``q_*_rad`` (14,) rad in YumiJoint order; ``state`` the PLC's state
    in the read-back; ``round_trip_s`` from the FC16 write to the read-back that carried the ack;
    ``reconnects`` during this call; ``step_limited``: ``q_target_rad`` is the step-limited point toward
    the caller's target (``PlcClient.send_toward``), not the target itself."""

    cmd_seq: int
    ack_seq: int
    q_target_rad: np.ndarray
    q_actual_rad: np.ndarray
    state: PlcState
    plc_heartbeat: int
    round_trip_s: float
    reconnects: int = 0
    step_limited: bool = False

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view, joints by URDF name."""
        return {
            "delivered": True,
            "cmd_seq": self.cmd_seq,
            "ack_seq": self.ack_seq,
            "state": self.state.name,
            "plc_heartbeat": self.plc_heartbeat,
            "round_trip_ms": round(self.round_trip_s * 1e3, 3),
            "reconnects": self.reconnects,
            "target": dict(zip(URDF_JOINT_NAMES, map(float, self.q_target_rad), strict=True)),
            "actual": dict(zip(URDF_JOINT_NAMES, map(float, self.q_actual_rad), strict=True)),
        }


def checked_targets(q_rad: ArrayLike, safety: SafetyConfig) -> np.ndarray:
    """The (14,) target as it travels (float32 values), refused whole before anything is written:
    InvalidInput for a wrong shape or a non-finite value, JointLimitError outside ABB's range."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (len(URDF_JOINT_NAMES),):
        raise InvalidInput(f"expected 14 joint targets in order {list(URDF_JOINT_NAMES)}, got shape {q.shape}")
    check_joint_limits(q, safety.limit_tol_rad, "refusing to send joint targets")  # before float32 could overflow
    q32 = q.astype(np.float32).astype(float)  # what travels in the registers
    check_joint_limits(q32, safety.limit_tol_rad, "refusing to send joint targets")
    return q32


def move_timeout_s(q_from_rad: np.ndarray, q_to_rad: np.ndarray, speed_scale: float) -> float:
    """Default time budget of a move: 1.5 x the synchronised move time at ``speed_scale`` x ABB's maximum
    axis speeds (the override the PLC reports in IR32), plus 1 s. Shapes (14,), rad."""
    duration_s = float(np.max(np.abs(np.asarray(q_to_rad) - q_from_rad) / (MAX_SPEED_RAD_S * speed_scale)))
    return 1.5 * duration_s + 1.0


def cancel_check(cancel: CancelHook | None) -> Callable[[], bool]:
    """The hook as a predicate: ``Event.is_set``, the callable itself, or never (None)."""
    if cancel is None:
        return lambda: False
    if isinstance(cancel, threading.Event):
        return cancel.is_set
    return cancel


def with_reconnects(result: SendResult, n: int) -> SendResult:
    """``result`` counting ``n`` more reconnects."""
    return replace(result, reconnects=result.reconnects + n)
