"""PC side of the robot-PC line protocol (InMoov, NAO), with the PLC client's safety contract.

::

    with get_profile("nao").client("127.0.0.1", 5810) as robot:
        result = robot.send_targets(q_rad)     # checked, sent, acknowledged -> LinkResult
        q_actual = robot.read_joints()

* **Limits before sending:** every target is checked against the profile's limits (and for being
  finite, with the right length) before a byte is written; a bad one raises :class:`JointLimitError`
  and nothing is sent.
* **Acknowledgement:** each SET waits for ``ACK <seq>`` within ``timeout_s``; an ``ERR`` answer raises
  :class:`RobotLinkError` naming the reason, silence raises it too (no ack).
* **Watchdog:** the robot PC holds when it hears nothing for its watchdog time; call :meth:`heartbeat`
  (PING) while idle, at least every ``heartbeat_period_s``. A latched fault is never cleared implicitly:
  call :meth:`reset`.
* **Dropped connection:** re-opened once (new HELLO) and the newest target re-sent with a fresh seq.
* **Moves** (:meth:`move_to`, as ``PlcClient.move_to``): a far target is approached as a stream of
  step-limited intermediate targets, each at most ``velocity_rad_s * lookahead_s`` ahead of the latest
  read-back per joint, so a robot PC without its own rate limit never gets a jump; ``wait`` waits for
  arrival; a cancel hook stops the robot (STOP) and raises :class:`MotionCancelled`.
* **Release:** :meth:`close` after a SET sends STOP (the robot holds, its watchdog disarms), as the PLC
  client releases control on close.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pose2robot.errors import MotionCancelled, Pose2RobotError
from pose2robot.robots.link.protocol import MAX_LINE, VERSION, LinkedRobot, Message, decode, encode

log = logging.getLogger(__name__)


class RobotLinkError(Pose2RobotError):
    """The robot PC is unreachable, did not acknowledge, or refused a command (exit code 4, like the PLC)."""

    exit_code = 4


@dataclass(frozen=True)
class LinkResult:
    """A delivered SET: its seq, the targets sent, the round trip (write -> ACK) and reconnects."""

    seq: int
    q_target_rad: np.ndarray
    round_trip_s: float
    reconnects: int = 0


@dataclass(frozen=True, eq=False)
class LinkState:
    """One read-back: the actual joints (rad, the profile's order) and the latched fault ("" if none)."""

    joint_names: tuple[str, ...]
    q_actual_rad: np.ndarray
    fault: str = ""

    @property
    def state(self) -> str:
        return "FAULTED" if self.fault else "OK"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view, joints by name (the keys of the service's robot state)."""
        return {
            "actual": dict(zip(self.joint_names, map(float, self.q_actual_rad), strict=True)),
            "state": self.state,
            "fault": {"text": f"{self.fault}: send RESET first"} if self.fault else None,
        }


@dataclass(frozen=True, eq=False)
class LinkMove:
    """Outcome of :meth:`RobotLinkClient.move_to`: the final SET's seq and round trip, the read-back after
    it (at arrival when waited for), how many SETs the approach took and the reconnects on the way."""

    joint_names: tuple[str, ...]
    cmd_seq: int
    q_target_rad: np.ndarray
    q_actual_rad: np.ndarray
    at_target: bool
    round_trip_s: float
    steps: int
    reconnects: int = 0

    @property
    def state(self) -> str:
        return "AT_TARGET" if self.at_target else "IN_MOTION"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view, joints by name (as ``plc.motion.SendResult.as_dict``)."""
        return {
            "delivered": True,
            "cmd_seq": self.cmd_seq,
            "state": self.state,
            "round_trip_ms": round(self.round_trip_s * 1e3, 3),
            "reconnects": self.reconnects,
            "steps": self.steps,
            "target": dict(zip(self.joint_names, map(float, self.q_target_rad), strict=True)),
            "actual": dict(zip(self.joint_names, map(float, self.q_actual_rad), strict=True)),
        }


#: How far ahead of the actual position a move's intermediate target may be, in seconds at the velocity limit.
LOOKAHEAD_S = 0.1
#: Arrival: every joint within this of its target (rad).
ARRIVAL_TOL_RAD = 1e-3
CancelHook = threading.Event | Callable[[], bool]


class RobotLinkClient:
    """TCP client of one robot PC (not thread-safe: one thread per client)."""

    def __init__(
        self,
        profile: LinkedRobot,
        host: str,
        port: int,
        *,
        timeout_s: float = 0.5,
        connect_timeout_s: float = 2.0,
        heartbeat_period_s: float = 0.1,
    ) -> None:
        self.profile, self.host, self.port = profile, host, port
        self.timeout_s, self.connect_timeout_s = timeout_s, connect_timeout_s
        self.heartbeat_period_s = heartbeat_period_s
        self._sock: socket.socket | None = None
        self._buf = b""
        self._seq = 0
        self.sent_lines = 0  #: lines written (tests check that a refused target sent nothing)
        self.sent_sets = 0  #: SETs acknowledged on this client
        self._armed = False  # a SET was acknowledged on this connection (close() then sends STOP)

    @property
    def where(self) -> str:
        return f"{self.profile.name} robot PC {self.host}:{self.port}"

    # ---- lifecycle ----------------------------------------------------------------------------------
    def connect(self) -> None:
        self.close()
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.connect_timeout_s)
        except OSError as exc:
            raise RobotLinkError(f"cannot connect to {self.where}: {exc}") from exc
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._write(encode("HELLO", text=f"{self.profile.name} {VERSION}"))
        answer = self._read_line()
        words = answer.text.split()
        if answer.kind != "READY" or words[:1] != [self.profile.name]:
            raise RobotLinkError(f"{self.where} refused the handshake: {answer.kind} {answer.text}")
        if words[2:3] != [",".join(self.profile.joint_names)]:
            raise RobotLinkError(
                f"{self.where} reports other joints than the {self.profile.name} profile: {words[1:3]}"
            )

    def close(self, release: bool = True) -> None:
        """Disconnect; after a SET on this connection first STOP (``release``): the robot holds and its
        watchdog disarms, so an idle robot PC does not latch a watchdog fault."""
        if release and self._armed and self._sock is not None:
            try:
                self.stop()
            except (RobotLinkError, _LinkDown) as exc:
                log.warning("could not release %s cleanly: %s", self.where, exc)
        if self._sock is not None:
            self._sock.close()
        self._sock, self._buf, self._armed = None, b"", False

    def __enter__(self) -> RobotLinkClient:
        self.connect()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # ---- commands -----------------------------------------------------------------------------------
    def send_targets(self, q_rad: Any) -> LinkResult:
        """Check, send and get acknowledged one joint target vector (the profile's order, rad)."""
        q = np.asarray(q_rad, dtype=float) if np.ndim(q_rad) else np.full(1, np.nan)
        self.profile.check_limits(q, f"{self.profile.name} target refused before sending")  # nothing is sent
        reconnects = 0
        while True:
            seq = self._next_seq()
            t0 = time.perf_counter()
            try:
                answer = self._request(encode("SET", seq, q), seq)
                break
            except _LinkDown as exc:
                if reconnects:
                    raise RobotLinkError(f"{self.where}: connection lost again after a reconnect: {exc}") from exc
                reconnects += 1
                self.connect()
        if answer.kind != "ACK":
            raise RobotLinkError(f"{self.where} refused SET {seq}: {answer.text}")
        self._armed = True
        self.sent_sets += 1
        return LinkResult(seq, q, time.perf_counter() - t0, reconnects)

    def read_state(self) -> LinkState:
        """The robot's actual joints and latched fault, whatever its state."""
        seq = self._next_seq()
        answer = self._checked(encode("GET", seq), seq)
        if answer.kind != "STATE" or answer.values is None:
            raise RobotLinkError(f"{self.where} answered GET with {answer.kind} {answer.text}")
        fault = "" if answer.text == "OK" else answer.text.removeprefix("FAULT:")
        return LinkState(self.profile.joint_names, answer.values, fault)

    def read_joints(self) -> np.ndarray:
        """The robot's actual joints (rad); :class:`RobotLinkError` if it reports a fault."""
        state = self.read_state()
        if state.fault:
            raise RobotLinkError(f"{self.where} is holding: FAULT:{state.fault}")
        return state.q_actual_rad

    def move_to(
        self,
        q_rad: Any,
        timeout_s: float | None = None,
        wait: bool = True,
        period_s: float = 0.01,
        *,
        lookahead_s: float = LOOKAHEAD_S,
        tol_rad: float = ARRIVAL_TOL_RAD,
        cancel: CancelHook | None = None,
    ) -> LinkMove:
        """Drive to a target of any distance (the profile's order, rad); see the module docstring.

        Each intermediate target lies on the way from the latest read-back to ``q_rad``, at most
        ``velocity_rad_s * lookahead_s`` from it per joint, and inside the limits (both ends are). With
        ``wait`` the read-back is polled (which also feeds the watchdog) until every joint is within
        ``tol_rad``. ``timeout_s`` (whole move) defaults to the slowest joint's time at its velocity limit
        x 2 + 1 s. Raises JointLimitError / InvalidInput before sending anything for a bad target,
        :class:`RobotLinkError` (fault, refused, no ack, timeout), :class:`MotionCancelled` after a cancel
        (the robot got a STOP).
        """
        q = self.profile.check_limits(
            np.asarray(q_rad, dtype=float) if np.ndim(q_rad) else np.full(1, np.nan),
            f"{self.profile.name} target refused before sending",
        )
        cancelled = _cancel_check(cancel)
        actual = self.read_joints()
        velocity = np.asarray(self.profile.velocity_rad_s, dtype=float)
        if timeout_s is None:
            timeout_s = 2.0 * float(np.max(np.abs(q - actual) / velocity)) + 1.0
        deadline = time.monotonic() + timeout_s
        max_step = velocity * lookahead_s
        steps = reconnects = 0
        while True:
            self._cancel_if(cancelled)
            ahead = np.abs(q - actual) > max_step
            via = np.where(ahead, actual + np.sign(q - actual) * max_step, q)
            via = np.clip(via, self.profile.lower_rad, self.profile.upper_rad)
            sent = self.send_targets(via)
            steps, reconnects = steps + 1, reconnects + sent.reconnects
            if not ahead.any():
                break
            self._check_deadline(deadline, timeout_s, "move")
            time.sleep(period_s)
            actual = self.read_joints()
        actual = self.read_joints()
        while wait and not np.all(np.abs(actual - q) <= tol_rad):
            self._cancel_if(cancelled)
            self._check_deadline(deadline, timeout_s, "arrival")
            time.sleep(period_s)
            actual = self.read_joints()
        at_target = bool(np.all(np.abs(actual - q) <= tol_rad))
        return LinkMove(self.profile.joint_names, sent.seq, q, actual, at_target, sent.round_trip_s, steps, reconnects)

    def _cancel_if(self, cancelled: Callable[[], bool]) -> None:
        if cancelled():
            try:
                self.stop()
            except RobotLinkError as exc:  # the caller asked for a stop; say so even if this one failed
                log.warning("%s: stop after cancel failed: %s", self.where, exc)
            raise MotionCancelled(f"{self.host}:{self.port}", self._seq)

    def _check_deadline(self, deadline: float, timeout_s: float, what: str) -> None:
        if time.monotonic() > deadline:
            raise RobotLinkError(f"{self.where}: {what} not finished within {timeout_s:.2f} s")

    def heartbeat(self) -> None:
        seq = self._next_seq()
        self._checked(encode("PING", seq), seq)

    def stop(self) -> None:
        """Hold where you are (target := actual; the watchdog disarms)."""
        seq = self._next_seq()
        self._checked(encode("STOP", seq), seq)
        self._armed = False

    def reset(self) -> None:
        seq = self._next_seq()
        self._checked(encode("RESET", seq), seq)

    # ---- wire ---------------------------------------------------------------------------------------
    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) % 1_000_000_000
        return self._seq

    def _checked(self, line: bytes, seq: int) -> Message:
        try:
            answer = self._request(line, seq)
        except _LinkDown as exc:
            raise RobotLinkError(f"{self.where}: {exc}") from exc
        if answer.kind == "ERR":
            raise RobotLinkError(f"{self.where} refused: {answer.text}")
        return answer

    def _request(self, line: bytes, seq: int) -> Message:
        if self._sock is None:
            self.connect()
        self._write(line)
        deadline = time.monotonic() + self.timeout_s
        while True:
            answer = self._read_line(deadline)
            if answer.seq == seq or (answer.kind == "ERR" and answer.seq == -1):
                return answer  # older answers (a late ACK of a re-sent command) are skipped

    def _write(self, line: bytes) -> None:
        assert self._sock is not None
        try:
            self._sock.sendall(line)
            self.sent_lines += 1
        except OSError as exc:
            raise _LinkDown(f"send failed: {exc}") from exc

    def _read_line(self, deadline: float | None = None) -> Message:
        assert self._sock is not None
        deadline = deadline if deadline is not None else time.monotonic() + self.timeout_s
        while b"\n" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise RobotLinkError(f"{self.where} did not answer within {self.timeout_s:.3f} s (no acknowledgement)")
            self._sock.settimeout(left)
            try:
                chunk = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError as exc:
                raise _LinkDown(f"receive failed: {exc}") from exc
            if not chunk:
                raise _LinkDown("the robot PC closed the connection")
            self._buf += chunk
            if len(self._buf) > 4 * MAX_LINE and b"\n" not in self._buf:
                raise RobotLinkError(f"{self.where} sent an over-long line")
        line, self._buf = self._buf.split(b"\n", 1)
        try:
            return decode(line, len(self.profile.joint_names))
        except Pose2RobotError as exc:
            raise RobotLinkError(f"{self.where} sent a malformed line: {exc}") from exc


class _LinkDown(Exception):
    """Internal: the TCP link failed; the caller may reconnect."""


def _cancel_check(cancel: CancelHook | None) -> Callable[[], bool]:
    if cancel is None:
        return lambda: False
    if isinstance(cancel, threading.Event):
        return cancel.is_set
    return cancel
