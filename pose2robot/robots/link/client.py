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
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from pose2robot.errors import Pose2RobotError
from pose2robot.robots.link.protocol import MAX_LINE, VERSION, LinkedRobot, Message, decode, encode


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

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
        self._sock, self._buf = None, b""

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
        return LinkResult(seq, q, time.perf_counter() - t0, reconnects)

    def read_joints(self) -> np.ndarray:
        """The robot's actual joints (rad); :class:`RobotLinkError` if it reports a fault."""
        seq = self._next_seq()
        answer = self._checked(encode("GET", seq), seq)
        if answer.kind != "STATE" or answer.values is None:
            raise RobotLinkError(f"{self.where} answered GET with {answer.kind} {answer.text}")
        if answer.text != "OK":
            raise RobotLinkError(f"{self.where} is holding: {answer.text}")
        return answer.values

    def heartbeat(self) -> None:
        seq = self._next_seq()
        self._checked(encode("PING", seq), seq)

    def stop(self) -> None:
        seq = self._next_seq()
        self._checked(encode("STOP", seq), seq)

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
