"""PC side of the PLC link: the only module that talks to pymodbus as a client.

::

    with PlcClient("192.168.125.10", 502) as plc:
        result = plc.send_targets(q_rad, timeout_s=0.5)   # one command, step-limited, acknowledged
        result = plc.move_to(q_far_rad)                   # far move: a stream of step-limited commands

Every command is one FC16 write of the 32-word holding block followed by FC4 reads of the input block until
``ack_seq == cmd_seq`` (delivered), a fault bit (PlcError) or the timeout (PlcError). Targets are checked
(finite, ABB range, step limit against the last read-back actual) before anything is written. Both pymodbus
failure channels, ``ModbusException`` (connection, timeout) and ``response.isError()`` (Modbus exception
answer), become :class:`PlcError`. A dropped connection is re-opened with exponential backoff and the
newest target re-sent with a fresh ``cmd_seq``; a watchdog or other PLC fault is never cleared implicitly:
call :meth:`reset`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import numpy as np
from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ModbusException

from pose2robot.errors import InvalidInput, JointLimitError, PlcError
from pose2robot.plc.codec import Command, Feedback, decode_feedback, encode_command, next_seq
from pose2robot.plc.registers import BLOCK_WORDS, CommandBits, HoldingRegister, RegisterMap, StatusBits
from pose2robot.plc.safety import SafetyConfig, check_target, step_toward
from pose2robot.twins.yumi.joints import MAX_SPEED_RAD_S, URDF_JOINT_NAMES, limit_violations

log = logging.getLogger(__name__)


class _LinkDown(Exception):
    """Internal: the TCP link failed (ModbusException / OSError); the caller may reconnect."""


@dataclass(frozen=True)
class SendResult:
    """Outcome of a delivered command. ``q_*_rad`` (14,) rad in YumiJoint order; ``round_trip_s`` from the
    FC16 write to the read-back that carried the ack; ``reconnects`` during this call."""

    cmd_seq: int
    ack_seq: int
    q_target_rad: np.ndarray
    q_actual_rad: np.ndarray
    status: StatusBits
    plc_heartbeat: int
    round_trip_s: float
    reconnects: int = 0

    def as_dict(self) -> dict:
        """JSON-ready view, joints by URDF name."""
        return {
            "delivered": True,
            "cmd_seq": self.cmd_seq,
            "ack_seq": self.ack_seq,
            "status": [b.name for b in StatusBits if b & self.status],
            "plc_heartbeat": self.plc_heartbeat,
            "round_trip_ms": round(self.round_trip_s * 1e3, 3),
            "reconnects": self.reconnects,
            "target": dict(zip(URDF_JOINT_NAMES, map(float, self.q_target_rad), strict=True)),
            "actual": dict(zip(URDF_JOINT_NAMES, map(float, self.q_actual_rad), strict=True)),
        }


class PlcClient:
    """Modbus TCP client for the register map of docs/plc.md (not thread-safe: one thread per client).

    ``request_timeout_s``: per Modbus request; ``reconnect_timeout_s``: how long to keep re-trying a lost
    connection (backoff ``backoff_s`` doubling up to ``backoff_max_s``); ``heartbeat_period_s``: while
    waiting, the heartbeat frame is re-written at least this often (keep it well below the watchdog hold
    time); ``plc_heartbeat_timeout_s``: IR30 unchanged this long means the PLC program is not scanning.
    """

    def __init__(
        self,
        host: str,
        port: int = 502,
        *,
        register_map: RegisterMap | None = None,
        safety: SafetyConfig | None = None,
        request_timeout_s: float = 0.5,
        reconnect_timeout_s: float = 2.0,
        backoff_s: float = 0.02,
        backoff_max_s: float = 0.5,
        heartbeat_period_s: float = 0.05,
        plc_heartbeat_timeout_s: float = 0.5,
    ) -> None:
        self.host, self.port = host, port
        self.map = register_map or RegisterMap()
        self.safety = safety or SafetyConfig()
        self.reconnect_timeout_s = reconnect_timeout_s
        self.backoff_s, self.backoff_max_s = backoff_s, backoff_max_s
        self.heartbeat_period_s = heartbeat_period_s
        self.plc_heartbeat_timeout_s = plc_heartbeat_timeout_s
        self._modbus = ModbusTcpClient(host, port=port, timeout=request_timeout_s, retries=0, reconnect_delay=0)
        self._seq = 0
        self._pc_heartbeat = 0
        self._last_cmd: Command | None = None
        self._last_write_s = 0.0
        self._plc_hb: tuple[int, float] | None = None
        self.last_feedback: Feedback | None = None

    # ---- lifecycle -----------------------------------------------------------------------------------
    def __enter__(self) -> PlcClient:
        self.connect()
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    @property
    def where(self) -> str:
        return f"PLC {self.host}:{self.port} unit {self.map.unit_id}"

    def connect(self) -> None:
        """Open the connection, re-trying with backoff for ``reconnect_timeout_s``; PlcError if it fails."""
        deadline = time.monotonic() + self.reconnect_timeout_s
        delay, tries = self.backoff_s, 0
        while True:
            tries += 1
            if self._modbus.connect():
                self._plc_hb = None
                self._last_cmd = None  # never re-write an old frame (old cmd_seq) on a new connection
                self._seq = self._read_written_seq()
                return
            if time.monotonic() + delay > deadline:
                raise PlcError(
                    f"{self.where} unreachable: no TCP connection after {tries} tries in "
                    f"{self.reconnect_timeout_s:.1f} s (check host, port and that the PLC server runs)"
                )
            time.sleep(delay)
            delay = min(2 * delay, self.backoff_max_s)

    def close(self, release: bool = True) -> None:
        """Release control (enable off, so the PLC holds and disarms its watchdog) and disconnect."""
        try:
            if release and self._last_cmd is not None and self._last_cmd.bits & CommandBits.ENABLE:
                fb = self._read()
                self._command(fb.q_actual_rad, CommandBits(0), time.monotonic() + 0.5)
        except (PlcError, _LinkDown) as exc:
            log.warning("could not release %s cleanly: %s", self.where, exc)
        finally:
            self._last_cmd = None
            self._modbus.close()

    # ---- Modbus I/O (both failure channels) ----------------------------------------------------------
    def _write(self, cmd: Command) -> None:
        try:
            rr = self._modbus.write_registers(self.map.hr_base, encode_command(cmd), device_id=self.map.unit_id)
        except (ModbusException, OSError) as exc:
            raise _LinkDown(f"FC16 write failed: {exc}") from exc
        if rr.isError():
            raise PlcError(f"{self.where} refused the FC16 write of HR{self.map.hr_base}..: {rr}")
        self._last_cmd, self._last_write_s = cmd, time.monotonic()

    def _read(self) -> Feedback:
        try:
            rr = self._modbus.read_input_registers(self.map.ir_base, count=BLOCK_WORDS, device_id=self.map.unit_id)
        except (ModbusException, OSError) as exc:
            raise _LinkDown(f"FC4 read failed: {exc}") from exc
        if rr.isError():
            raise PlcError(f"{self.where} refused the FC4 read of IR{self.map.ir_base}..: {rr}")
        fb = decode_feedback(rr.registers)
        now = time.monotonic()
        if self._plc_hb is None or fb.plc_heartbeat != self._plc_hb[0]:
            self._plc_hb = (fb.plc_heartbeat, now)
        elif now - self._plc_hb[1] > self.plc_heartbeat_timeout_s:
            raise PlcError(
                f"{self.where}: PLC heartbeat (IR30) stuck at {fb.plc_heartbeat} for "
                f"{now - self._plc_hb[1]:.2f} s; the PLC program is not scanning"
            )
        self.last_feedback = fb
        return fb

    def _read_written_seq(self) -> int:
        """HR28 as the PLC holds it: continuing after it guarantees the next cmd_seq is new to the PLC."""
        address = self.map.hr_base + HoldingRegister.CMD_SEQ
        try:
            rr = self._modbus.read_holding_registers(address, count=1, device_id=self.map.unit_id)
        except (ModbusException, OSError) as exc:
            self._modbus.close()
            raise PlcError(f"{self.where}: connected but the FC3 read of HR{address} failed: {exc}") from exc
        if rr.isError():
            raise PlcError(f"{self.where} refused the FC3 read of HR{address} (wrong unit id?): {rr}")
        return int(rr.registers[0])

    def _keepalive(self) -> None:
        """Re-write the last frame with a new PC heartbeat if the last write is older than the period."""
        cmd = self._last_cmd
        if cmd is not None and time.monotonic() - self._last_write_s >= self.heartbeat_period_s:
            self._pc_heartbeat = (self._pc_heartbeat + 1) & 0xFFFF
            self._write(Command(cmd.q_target_rad, cmd.cmd_seq, cmd.bits, self._pc_heartbeat))

    @staticmethod
    def _raise_fault(fb: Feedback, where: str) -> None:
        if fb.status & StatusBits.FAULT:
            raise PlcError(f"{where} is faulted: {fb.fault_text} (code {fb.fault_code}); call reset() first")

    def _command(self, q_rad: np.ndarray, bits: CommandBits, deadline: float) -> tuple[Command, Feedback, float]:
        """Write one new command and wait for its ack: (command, feedback carrying the ack, round trip s)."""
        self._seq = next_seq(self._seq)
        if self.last_feedback is not None and self._seq == self.last_feedback.ack_seq:
            self._seq = next_seq(self._seq)  # an ack that is already there would read as delivered
        self._pc_heartbeat = (self._pc_heartbeat + 1) & 0xFFFF
        cmd = Command(q_rad, self._seq, bits, self._pc_heartbeat)
        t0 = time.perf_counter()
        self._write(cmd)
        poll_s = 0.0002
        while True:
            fb = self._read()
            if fb.ack_seq == cmd.cmd_seq:
                return cmd, fb, time.perf_counter() - t0
            self._raise_fault(fb, self.where)
            if time.monotonic() > deadline:
                raise PlcError(
                    f"{self.where} did not acknowledge cmd_seq {cmd.cmd_seq} in time (ack_seq is "
                    f"{fb.ack_seq}, status {fb.status!r}); target not delivered"
                )
            time.sleep(poll_s)
            poll_s = min(2 * poll_s, 0.005)
            self._keepalive()

    # ---- public API ----------------------------------------------------------------------------------
    def read_feedback(self) -> Feedback:
        """One FC4 read of the input block (reconnecting if needed)."""
        return self._with_reconnect(self._read)[0]

    def _checked(self, q_rad) -> np.ndarray:
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (len(URDF_JOINT_NAMES),):
            raise InvalidInput(f"expected 14 joint targets in order {list(URDF_JOINT_NAMES)}, got shape {q.shape}")
        q32 = q.astype(np.float32).astype(float)  # what travels in the registers
        problems = limit_violations(q32, tol_rad=self.safety.limit_tol_rad)
        if problems:
            cls = InvalidInput if not np.all(np.isfinite(q)) else JointLimitError
            raise cls("refusing to send joint targets: " + "; ".join(problems))
        return q32

    def _with_reconnect(self, fn):
        """Run ``fn()``; on a lost link reconnect (backoff) and run it again, fresh. Returns (value, n)."""
        reconnects = 0
        while True:
            try:
                if not self._modbus.connected:
                    self.connect()
                return fn(), reconnects
            except _LinkDown as exc:
                log.warning("%s: link lost (%s); reconnecting", self.where, exc)
                self._modbus.close()
                reconnects += 1
                self.connect()  # raises PlcError after reconnect_timeout_s

    def send_targets(self, q_rad, timeout_s: float = 0.5) -> SendResult:
        """Deliver one (14,) target set (rad, YumiJoint order) and return the acknowledged read-back.

        Raises JointLimitError / InvalidInput before writing anything if a target is non-finite, outside
        ABB's range or more than the step limit from the actual position; PlcError if the PLC is
        unreachable, faulted, or does not acknowledge within ``timeout_s`` (per attempt).
        """
        q = self._checked(q_rad)

        def attempt() -> SendResult:
            fb = self._read()
            self._raise_fault(fb, self.where)
            why = check_target(q, fb.q_actual_rad, self.safety)
            if why is not None:
                raise JointLimitError(f"refusing to send joint targets: {why.message}")
            cmd, fb, rtt = self._command(q, CommandBits.ENABLE, time.monotonic() + timeout_s)
            return SendResult(cmd.cmd_seq, fb.ack_seq, q, fb.q_actual_rad, fb.status, fb.plc_heartbeat, rtt)

        result, reconnects = self._with_reconnect(attempt)
        return result if not reconnects else _with_reconnects(result, reconnects)

    def move_to(self, q_rad, timeout_s: float | None = None, wait: bool = True, period_s: float = 0.01):
        """Drive to a (14,) target of any distance: stream step-limited intermediate targets on the straight
        joint-space line from the actual position, then the target itself; with ``wait`` also wait for
        AT_TARGET. ``timeout_s`` defaults to 1.5 x the move time at full speed + 1 s. Returns the last
        SendResult (with the read-back at arrival when ``wait``)."""
        q = self._checked(q_rad)
        fb = self.read_feedback()
        self._raise_fault(fb, self.where)
        if timeout_s is None:
            timeout_s = 1.5 * float(np.max(np.abs(q - fb.q_actual_rad) / MAX_SPEED_RAD_S)) + 1.0
        deadline = time.monotonic() + timeout_s
        reconnects = 0
        while True:
            via = step_toward(self.last_feedback.q_actual_rad, q, self.safety)
            result = self.send_targets(via, timeout_s=max(deadline - time.monotonic(), 0.05))
            reconnects += result.reconnects
            if np.array_equal(via, q):
                break
            if time.monotonic() > deadline:
                raise PlcError(f"{self.where}: move not finished within {timeout_s:.2f} s")
            time.sleep(period_s)
        while wait and not result.status & StatusBits.AT_TARGET:
            if time.monotonic() > deadline:
                raise PlcError(f"{self.where}: robot did not reach the target within {timeout_s:.2f} s")
            time.sleep(period_s)
            try:
                fb = self._wait_step()
            except _LinkDown as exc:  # re-send the newest target with a fresh cmd_seq
                log.warning("%s: link lost while moving (%s); reconnecting", self.where, exc)
                self._modbus.close()
                result = self.send_targets(q, timeout_s=max(deadline - time.monotonic(), 0.05))
                reconnects += 1 + result.reconnects
                continue
            result = replace(
                result,
                ack_seq=fb.ack_seq,
                q_actual_rad=fb.q_actual_rad,
                status=fb.status,
                plc_heartbeat=fb.plc_heartbeat,
            )
        return _with_reconnects(result, reconnects)

    def _wait_step(self) -> Feedback:
        self._keepalive()
        fb = self._read()
        self._raise_fault(fb, self.where)
        if fb.ack_seq != self._seq:
            raise PlcError(f"{self.where} lost the target while moving (ack_seq {fb.ack_seq}, status {fb.status!r})")
        if fb.status & StatusBits.WATCHDOG:
            raise PlcError(f"{self.where} is holding: its watchdog saw a stale PC heartbeat")
        return fb

    def stop(self, timeout_s: float = 0.5) -> Feedback:
        """Controlled stop: STOP with a fresh cmd_seq, so the PLC discards the latched target, the robot
        stops and holds, and the watchdog disarms. A faulted PLC has stopped the robot already: nothing is
        written. The connection stays open; a later send takes control again. Returns the read-back that
        acknowledges the stop (or shows the fault); PlcError when unreachable or not acknowledged within
        ``timeout_s``."""

        def attempt() -> Feedback:
            fb = self._read()
            if fb.status & StatusBits.FAULT:
                return fb
            try:
                return self._command(fb.q_actual_rad, CommandBits.STOP, time.monotonic() + timeout_s)[1]
            except PlcError:
                if self.last_feedback is not None and self.last_feedback.status & StatusBits.FAULT:
                    return self.last_feedback  # faulted while stopping: the fault has stopped the robot
                raise

        return self._with_reconnect(attempt)[0]

    def reset(self, timeout_s: float = 0.5) -> Feedback:
        """Clear a latched fault: RESET with a fresh cmd_seq; the robot holds its actual position."""

        def attempt() -> Feedback:
            fb = self._read()
            _, fb, _ = self._command(
                fb.q_actual_rad, CommandBits.RESET | CommandBits.ENABLE, time.monotonic() + timeout_s
            )
            if fb.status & StatusBits.FAULT:
                raise PlcError(f"{self.where} still faulted after reset: {fb.fault_text}")
            return fb

        return self._with_reconnect(attempt)[0]


def _with_reconnects(result: SendResult, n: int) -> SendResult:
    return replace(result, reconnects=result.reconnects + n)
