"""The service's door to the robot cell: one PLC address, one commander at a time, stoppable moves.

``PlcClient`` is not thread-safe and keeps no heartbeat between calls, so every robot operation opens its
own short connection (a few ms on a LAN) and closes it when done; closing releases control (ENABLE off),
so the PLC holds position and disarms its watchdog while the service is idle (docs/plc.md, "Watchdog").

Moves (:meth:`RobotLink.move_to`) are the step-limited stream of ``PlcClient.move_to`` — intermediate
targets on the straight joint-space line, each at most 0.9 x the step limit ahead, then the target, then
waiting for AT_TARGET while re-sending it as the heartbeat — written here with the public client API so
that :meth:`RobotLink.stop` can cut a move short between two commands: a stop bumps a generation counter;
every move (running or queued) started under an older generation ends with :class:`MotionStopped` at its
next step, and the stop then sends the PLC a controlled stop (``PlcClient.stop``: STOP, the latched
target discarded, the robot holds, the watchdog disarmed). Reading the state uses its own connection and
never waits for a move.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pose2robot.errors import InvalidInput, JointLimitError, PlcError
from pose2robot.plc.client import PlcClient, SendResult
from pose2robot.plc.codec import Feedback
from pose2robot.plc.registers import StatusBits
from pose2robot.plc.safety import SafetyConfig, step_toward
from pose2robot.service.errors import ServiceError
from pose2robot.twins.yumi.joints import MAX_SPEED_RAD_S, URDF_JOINT_NAMES, limit_violations

log = logging.getLogger(__name__)
#: Period of the command stream of a move (s), as PlcClient.move_to.
STEP_PERIOD_S = 0.01


class MotionStopped(ServiceError):
    def __init__(self) -> None:
        super().__init__(
            409,
            "MotionStopped",
            "the move was cut short by POST /api/robot/stop; the robot holds where it stopped; send again to continue",
        )


class RobotLink:
    """Robot operations on the PLC at ``host:port``; ``client_factory(host, port, **kw)`` builds a client
    (default :class:`PlcClient`). ``last_error`` / ``last_ok_s`` describe the latest PLC exchange."""

    def __init__(
        self,
        host: str,
        port: int,
        connect_timeout_s: float = 1.0,
        ack_timeout_s: float = 0.5,
        client_factory: Callable[..., Any] = PlcClient,
    ) -> None:
        self.host, self.port = host, port
        self.ack_timeout_s = ack_timeout_s
        self._connect_timeout_s = connect_timeout_s
        self._factory = client_factory
        self._command_lock = threading.Lock()  # one commander at a time
        self._gen_lock = threading.Lock()
        self._generation = 0
        self.last_error: str | None = None
        self.last_ok_s: float | None = None

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    def _client(self) -> Any:
        return self._factory(
            self.host,
            self.port,
            reconnect_timeout_s=self._connect_timeout_s,
            request_timeout_s=max(self.ack_timeout_s, 0.2),
        )

    def _record(self, fn: Callable[[], Any]) -> Any:
        try:
            out = fn()
        except PlcError as exc:
            self.last_error = str(exc)
            raise
        self.last_error, self.last_ok_s = None, time.time()
        return out

    # ---- read ------------------------------------------------------------------------------------
    def state(self) -> Feedback:
        """One read-back of the PLC's input block (own connection; never waits for a running move)."""

        def read() -> Feedback:
            with self._client() as plc:
                return plc.read_feedback()

        return self._record(read)

    # ---- move ------------------------------------------------------------------------------------
    def _generation_now(self) -> int:
        with self._gen_lock:
            return self._generation

    def _check(self, generation: int) -> None:
        if self._generation_now() != generation:
            raise MotionStopped()

    def move_to(self, q_rad: np.ndarray, timeout_s: float | None = None, wait: bool = True) -> SendResult:
        """Drive to a (14,) target (rad, YumiJoint order) and wait until the PLC reports AT_TARGET.
        ``timeout_s`` defaults to 1.5 x the move time at full speed + 1 s. Raises PlcError (unreachable,
        faulted, no ack, timeout), JointLimitError (unsafe target, nothing written) or MotionStopped.
        ``wait`` must be True (PlcClient's signature): the connection is closed after the move, and
        releasing control before arrival would stop the robot short."""
        if not wait:
            raise ValueError("RobotLink.move_to always waits for arrival (wait=True)")
        generation = self._generation_now()
        q = _checked(q_rad)
        with self._command_lock:
            self._check(generation)
            return self._record(lambda: self._move(q, generation, timeout_s))

    def _move(self, q: np.ndarray, generation: int, timeout_s: float | None) -> SendResult:
        with self._client() as plc:
            fb = plc.read_feedback()
            if fb.status & StatusBits.FAULT:
                raise PlcError(f"PLC {self.address} is faulted: {fb.fault_text}; POST /api/robot/reset first")
            if timeout_s is None:
                timeout_s = 1.5 * float(np.max(np.abs(q - fb.q_actual_rad) / MAX_SPEED_RAD_S)) + 1.0
            deadline = time.monotonic() + timeout_s
            while True:  # stream step-limited targets
                self._check(generation)
                via = step_toward(plc.last_feedback.q_actual_rad, q, plc.safety)
                result = plc.send_targets(via, timeout_s=self.ack_timeout_s)
                if np.array_equal(via, q):
                    break
                self._wait(deadline, timeout_s, "move")
            while not result.status & StatusBits.AT_TARGET:  # re-send the target as the heartbeat
                self._check(generation)
                self._wait(deadline, timeout_s, "arrival")
                result = plc.send_targets(q, timeout_s=self.ack_timeout_s)
            return result

    def _wait(self, deadline: float, timeout_s: float, what: str) -> None:
        if time.monotonic() > deadline:
            raise PlcError(f"PLC {self.address}: {what} not finished within {timeout_s:.2f} s")
        time.sleep(STEP_PERIOD_S)

    # ---- stop / reset ------------------------------------------------------------------------------
    def stop(self) -> Feedback:
        """Cut short every running or queued move of this service and send a controlled stop (STOP: the
        robot holds, the watchdog disarms). A faulted PLC has stopped the robot already and is left as it is."""
        with self._gen_lock:
            self._generation += 1
        with self._command_lock:  # the running move ends within one step (~10 ms)

            def hold() -> Feedback:
                with self._client() as plc:
                    return plc.stop(timeout_s=self.ack_timeout_s)

            return self._record(hold)

    def reset(self) -> Feedback:
        """Clear a latched PLC fault (RESET with a fresh cmd_seq; the robot holds its actual position)."""
        with self._command_lock:

            def reset() -> Feedback:
                with self._client() as plc:
                    return plc.reset(timeout_s=self.ack_timeout_s)

            return self._record(reset)


def _checked(q_rad: np.ndarray) -> np.ndarray:
    """The (14,) target as it will travel (float32), refused whole before any intermediate step is sent."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (len(URDF_JOINT_NAMES),):
        raise InvalidInput(f"expected 14 joint targets in order {list(URDF_JOINT_NAMES)}, got shape {q.shape}")
    q32 = q.astype(np.float32).astype(float)
    problems = limit_violations(q32, tol_rad=SafetyConfig().limit_tol_rad)
    if problems:
        cls = InvalidInput if not np.all(np.isfinite(q)) else JointLimitError
        raise cls("refusing to send joint targets: " + "; ".join(problems))
    return q32
