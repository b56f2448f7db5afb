"""PC side of the PLC link: the only module that talks to pymodbus as a client.

::

    with PlcClient("192.168.125.10", 502) as plc:
        result = plc.send_targets(q_rad, timeout_s=0.5)   # one command, step-limited, acknowledged
        result = plc.move_to(q_far_rad)                   # far move: a stream of step-limited commands
        result = plc.move_to(q_far_rad, cancel=event)     # ... that a threading.Event (or callable) cuts short

Every command is one FC16 write of the 32-word holding block followed by FC4 reads of the input block until
``ack_seq == cmd_seq`` (delivered), a fault (PlcError) or the timeout (PlcError). Targets are checked
(finite, ABB range, step limit against the last read-back actual) before anything is written. Both pymodbus
failure channels, ``ModbusException`` (connection, timeout) and ``response.isError()`` (Modbus exception
answer), become :class:`PlcError`. A dropped connection is re-opened with exponential backoff and the
newest target re-sent with a fresh ``cmd_seq``; a watchdog or other PLC fault is never cleared implicitly:
call :meth:`reset`. A PLC whose state changes underneath a move (it restarted, or another PC commanded it)
ends the move with ``PlcError(kind=STATE_CHANGED)``: a link fault, not bad input.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import replace
from types import TracebackType
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike
from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ModbusException

from pose2robot.errors import InvalidInput, MotionCancelled, PlcError, PlcErrorKind
from pose2robot.plc.codec import Command, Feedback, decode_feedback, encode_command, next_seq, seq_ahead
from pose2robot.plc.motion import (
    STEP_PERIOD_S,
    CancelHook,
    MoveBudget,
    SendResult,
    cancel_check,
    checked_targets,
    move_timeout_s,
    with_reconnects,
)
from pose2robot.plc.registers import IR_WORDS, CommandBits, HoldingRegister, PlcState, RegisterMap
from pose2robot.plc.safety import SafetyConfig, check_target, step_toward

__all__ = ["CancelHook", "PlcClient", "SendResult"]
log = logging.getLogger(__name__)
T = TypeVar("T")
Kind = PlcErrorKind


class _LinkDown(Exception):
    """Internal: the TCP link failed (ModbusException / OSError); the caller may reconnect."""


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
        # Any: pymodbus' client is only partly annotated (connect/close are untyped)
        self._modbus: Any = ModbusTcpClient(host, port=port, timeout=request_timeout_s, retries=0, reconnect_delay=0)
        self._seq = 0
        self._written_seq = 0  #: cmd_seq of the last new command written (it may have landed even if the write failed)
        self._pc_heartbeat = 0
        self._last_cmd: Command | None = None
        self._last_write_s = 0.0
        self._plc_hb: tuple[int, float] | None = None
        self.last_feedback: Feedback | None = None

    # ---- lifecycle -----------------------------------------------------------------------------------
    def __enter__(self) -> PlcClient:
        self.connect()
        return self

    def __exit__(
        self, _type: type[BaseException] | None, _exc: BaseException | None, _tb: TracebackType | None
    ) -> None:
        self.close()

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    @property
    def where(self) -> str:
        return f"PLC {self.address} unit {self.map.unit_id}"

    def _error(self, kind: PlcErrorKind, message: str, fb: Feedback | None = None) -> PlcError:
        if fb is not None and fb.fault_code:
            joint = None if fb.fault_joint is None else fb.fault_joint.urdf_name
            return PlcError(kind, self.address, message, fault_code=int(fb.fault_code), fault_joint=joint)
        return PlcError(kind, self.address, message)

    def connect(self) -> None:
        """Open the connection, re-trying with backoff for ``reconnect_timeout_s``; PlcError if it fails."""
        deadline = time.monotonic() + self.reconnect_timeout_s
        delay, tries = self.backoff_s, 0
        while True:
            tries += 1
            if self._modbus.connect():
                self._plc_hb = None
                self._last_cmd = None  # never re-write an old frame (old cmd_seq) on a new connection
                try:
                    self._seq = self._resume_seq()
                    return
                except _LinkDown:
                    self._modbus.close()
            if time.monotonic() + delay > deadline:
                raise self._error(
                    Kind.UNREACHABLE,
                    f"{self.where} unreachable: no TCP connection after {tries} tries in "
                    f"{self.reconnect_timeout_s:.1f} s (check host, port and that the PLC server runs)",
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
            raise self._error(Kind.REFUSED, f"{self.where} refused the FC16 write of HR{self.map.hr_base}..: {rr}")
        self._last_cmd, self._last_write_s = cmd, time.monotonic()

    def _read(self) -> Feedback:
        try:
            rr = self._modbus.read_input_registers(self.map.ir_base, count=IR_WORDS, device_id=self.map.unit_id)
        except (ModbusException, OSError) as exc:
            raise _LinkDown(f"FC4 read failed: {exc}") from exc
        if rr.isError():
            raise self._error(Kind.REFUSED, f"{self.where} refused the FC4 read of IR{self.map.ir_base}..: {rr}")
        try:
            fb = decode_feedback(rr.registers)
        except InvalidInput as exc:
            raise self._error(
                Kind.PROTOCOL, f"{self.where} sent an input block that breaks docs/plc.md: {exc}"
            ) from None
        now = time.monotonic()
        if self._plc_hb is None or fb.plc_heartbeat != self._plc_hb[0]:
            self._plc_hb = (fb.plc_heartbeat, now)
        elif now - self._plc_hb[1] > self.plc_heartbeat_timeout_s:
            raise self._error(
                Kind.NOT_SCANNING,
                f"{self.where}: PLC heartbeat (IR30) stuck at {fb.plc_heartbeat} for "
                f"{now - self._plc_hb[1]:.2f} s; the PLC program is not scanning",
            )
        self.last_feedback = fb
        return fb

    def _resume_seq(self) -> int:
        """Where to continue the cmd_seq count on a new connection: after HR28 (the last frame written),
        or after IR28 (the last one acknowledged) when that is ahead, e.g. after someone replayed an old
        frame into HR28. The PLC accepts only cmd_seqs ahead of the last one it processed."""
        written = self._read_written_seq()
        acked = self._read().ack_seq
        return acked if seq_ahead(acked, written) else written

    def _read_written_seq(self) -> int:
        """HR28 as the PLC holds it: continuing after it guarantees the next cmd_seq is new to the PLC."""
        address = self.map.hr_base + HoldingRegister.CMD_SEQ
        try:
            rr = self._modbus.read_holding_registers(address, count=1, device_id=self.map.unit_id)
        except (ModbusException, OSError) as exc:
            self._modbus.close()
            raise self._error(
                Kind.UNREACHABLE, f"{self.where}: connected but the FC3 read of HR{address} failed: {exc}"
            ) from exc
        if rr.isError():
            raise self._error(Kind.REFUSED, f"{self.where} refused the FC3 read of HR{address} (wrong unit id?): {rr}")
        return int(rr.registers[0])

    def _keepalive(self) -> None:
        """Re-write the last frame with a new PC heartbeat if the last write is older than the period."""
        cmd = self._last_cmd
        if cmd is not None and time.monotonic() - self._last_write_s >= self.heartbeat_period_s:
            self._pc_heartbeat = (self._pc_heartbeat + 1) & 0xFFFF
            self._write(Command(cmd.q_target_rad, cmd.cmd_seq, cmd.bits, self._pc_heartbeat))

    def _raise_fault(self, fb: Feedback) -> None:
        if fb.faulted:
            raise self._error(
                Kind.FAULTED, f"{self.where} is faulted: {fb.fault_text} (code {fb.fault_code}); call reset() first", fb
            )

    def _command(self, q_rad: np.ndarray, bits: CommandBits, deadline: float) -> tuple[Command, Feedback, float]:
        """Write one new command and wait for its ack: (command, feedback carrying the ack, round trip s)."""
        self._seq = next_seq(self._seq)
        if self.last_feedback is not None and self._seq == self.last_feedback.ack_seq:
            self._seq = next_seq(self._seq)  # an ack that is already there would read as delivered
        self._pc_heartbeat = (self._pc_heartbeat + 1) & 0xFFFF
        cmd = Command(q_rad, self._seq, bits, self._pc_heartbeat)
        t0 = time.perf_counter()
        self._written_seq = cmd.cmd_seq
        self._write(cmd)
        poll_s = 0.0002
        while True:
            fb = self._read()
            if fb.ack_seq == cmd.cmd_seq:
                return cmd, fb, time.perf_counter() - t0
            self._raise_fault(fb)
            if time.monotonic() > deadline:
                raise self._error(
                    Kind.NO_ACK,
                    f"{self.where} did not acknowledge cmd_seq {cmd.cmd_seq} in time (ack_seq is "
                    f"{fb.ack_seq}, state {fb.state.name}); target not delivered",
                )
            time.sleep(poll_s)
            poll_s = min(2 * poll_s, 0.005)
            self._keepalive()

    def _with_reconnect(self, fn: Callable[[int], T]) -> tuple[T, int]:
        """Run ``fn(reconnects so far)``; on a lost link reconnect (backoff) and run it again, fresh.
        Returns (value, reconnects)."""
        reconnects = 0
        while True:
            try:
                if not self._modbus.connected:
                    self.connect()
                return fn(reconnects), reconnects
            except _LinkDown as exc:
                log.warning("%s: link lost (%s); reconnecting", self.where, exc)
                self._modbus.close()
                reconnects += 1
                self.connect()  # raises PlcError after reconnect_timeout_s

    # ---- public API ----------------------------------------------------------------------------------
    def read_feedback(self) -> Feedback:
        """One FC4 read of the input block (reconnecting if needed)."""
        return self._with_reconnect(lambda _n: self._read())[0]

    def _checked(self, q_rad: ArrayLike) -> np.ndarray:
        return checked_targets(q_rad, self.safety)

    def _deliver(
        self, q: np.ndarray, ack_timeout_s: float, acked_before: int | None, toward: bool = False
    ) -> SendResult:
        """One checked target (already ``_checked``), acknowledged, reconnecting on a lost link.

        ``acked_before``: the cmd_seq the PLC acknowledged last in the running move (None outside a move).
        A step refusal is bad input only when it is the caller's own target against the position the
        caller could know; after a reconnect (or inside a move, whose targets are planned from the last
        read-back) it means the PLC's state changed underneath: PlcError STATE_CHANGED. ``toward``: a target
        beyond the step limit from the read-back actual is replaced by the step-limited point toward it
        (:func:`step_toward`)."""

        ours = {acked_before}  # acks the move may find: its last one, or this call's frame that landed before a drop

        def attempt(reconnects: int) -> SendResult:
            fb = self._read()
            self._raise_fault(fb)
            if reconnects:
                ours.add(self._written_seq)
            if acked_before is not None and fb.ack_seq not in ours:
                how = " after reconnecting" if reconnects else ""
                raise self._state_changed(fb, f"its ack_seq is {fb.ack_seq}{how}, the move's last was {acked_before}")
            q_send = step_toward(fb.q_actual_rad, q, self.safety) if toward else q
            why = check_target(q_send, fb.q_actual_rad, self.safety)
            if why is not None:
                if reconnects or acked_before is not None:
                    raise self._state_changed(fb, f"the actual position moved: {why.message}")
                raise why.error("refusing to send joint targets")
            cmd, fb, rtt = self._command(q_send, CommandBits.ENABLE, time.monotonic() + ack_timeout_s)
            limited = toward and not np.array_equal(q_send, q)
            return SendResult(cmd.cmd_seq, fb.ack_seq, q_send, fb.q_actual_rad, fb.state, fb.plc_heartbeat, rtt,
                              step_limited=limited)  # fmt: skip

        result, reconnects = self._with_reconnect(attempt)
        return result if not reconnects else with_reconnects(result, reconnects)

    def _state_changed(self, fb: Feedback, what: str) -> PlcError:
        restarted = " (ack_seq 0: the PLC restarted)" if fb.ack_seq == 0 else ""
        return self._error(
            Kind.STATE_CHANGED,
            f"{self.where}: the PLC state changed underneath the move: {what}{restarted}; nothing more was "
            "sent. Check the cell (did the PLC restart, or did another PC command it?), then send again",
            fb,
        )

    def send_targets(self, q_rad: ArrayLike, timeout_s: float = 0.5) -> SendResult:
        """Deliver one (14,) target set (rad, YumiJoint order) and return the acknowledged read-back.

        Raises JointLimitError / InvalidInput before writing anything if a target is non-finite, outside
        ABB's range or more than the step limit from the actual position; PlcError if the PLC is
        unreachable, faulted, or does not acknowledge within ``timeout_s`` (per attempt), or if after a
        reconnect the target is no longer within the step limit (STATE_CHANGED).
        """
        return self._deliver(self._checked(q_rad), timeout_s, None)

    def send_toward(self, q_rad: ArrayLike, timeout_s: float = 0.5) -> SendResult:
        """One command of a stream: as :meth:`send_targets`, but a target more than the step limit from the
        actual position (the robot held while the stream stalled, or lags behind it) is sent step-limited:
        the point 0.9 x the step limit along the joint-space line toward it (:func:`step_toward`, as
        :meth:`move_to` plans). The result's ``q_target_rad`` is what was sent; the stream's next commands
        catch up. The target itself must still be finite and inside ABB's range (JointLimitError /
        InvalidInput, nothing written)."""
        return self._deliver(self._checked(q_rad), timeout_s, None, toward=True)

    def move_to(
        self,
        q_rad: ArrayLike,
        timeout_s: float | None = None,
        wait: bool = True,
        period_s: float = STEP_PERIOD_S,
        *,
        ack_timeout_s: float | None = None,
        cancel: CancelHook | None = None,
    ) -> SendResult:
        """Drive to a (14,) target of any distance (rad, YumiJoint order) and return the last SendResult
        (with the read-back at arrival when ``wait``).

        Streams step-limited intermediate targets on the straight joint-space line from the actual
        position, each planned from the latest read-back and at most 0.9 x the step limit ahead, every
        ``period_s``, then the target itself; with ``wait`` it then waits for AT_TARGET, re-writing the
        heartbeat. ``timeout_s`` (whole move) defaults to ``motion.move_timeout_s`` at the speed override the
        PLC reports (IR32), re-derived from the remaining distance whenever the override changes.
        ``ack_timeout_s``: per command (default: the time left). ``cancel``: checked before every command
        and every wait step; once it is set (Event) or returns True (callable) the robot gets a controlled
        stop and :class:`MotionCancelled` is raised.

        Raises JointLimitError / InvalidInput for an unsafe target (nothing written), PlcError when the
        PLC is unreachable, faulted, holding, does not acknowledge, reports a 0 % override, the move is
        not finished in time, or its state changes underneath the move (STATE_CHANGED).
        """
        q = self._checked(q_rad)
        cancelled = cancel_check(cancel)
        fb = self.read_feedback()
        while fb.state == PlcState.STARTING:  # no scan published yet (a stalled PLC raises NOT_SCANNING)
            time.sleep(period_s)
            fb = self.read_feedback()
        self._raise_fault(fb)
        budget = self._budget(q, fb, timeout_s)
        acked: int | None = fb.ack_seq
        result: SendResult | None = None
        reconnects = 0
        while True:  # stream step-limited targets
            self._cancel_if(cancelled, acked)
            latest = self.last_feedback or fb
            if timeout_s is None and latest.speed_override != budget.speed_override:
                budget = self._budget(q, latest, None)
            via = step_toward(latest.q_actual_rad, q, self.safety)
            left_s = max(budget.deadline - time.monotonic(), 0.05)
            result = self._deliver(via, left_s if ack_timeout_s is None else ack_timeout_s, acked)
            acked, reconnects = result.cmd_seq, reconnects + result.reconnects
            if np.array_equal(via, q):
                break
            self._check_deadline(budget, "move")
            time.sleep(period_s)
        while wait and result.state != PlcState.AT_TARGET:
            self._cancel_if(cancelled, acked)
            self._check_deadline(budget, "arrival")
            time.sleep(period_s)
            try:
                fb = self._wait_step(acked)
            except _LinkDown as exc:  # re-send the newest target with a fresh cmd_seq
                log.warning("%s: link lost while moving (%s); reconnecting", self.where, exc)
                self._modbus.close()
                result = self._deliver(q, max(budget.deadline - time.monotonic(), 0.05), acked)
                acked, reconnects = result.cmd_seq, reconnects + 1 + result.reconnects
                continue
            if timeout_s is None and fb.speed_override != budget.speed_override:
                budget = self._budget(q, fb, None)
            result = replace(
                result, ack_seq=fb.ack_seq, q_actual_rad=fb.q_actual_rad, state=fb.state, plc_heartbeat=fb.plc_heartbeat
            )
        return with_reconnects(result, reconnects)

    def _budget(self, q: np.ndarray, fb: Feedback, timeout_s: float | None) -> MoveBudget:
        """The time budget for the rest of a move from ``fb``: ``timeout_s`` if given, else
        ``motion.move_timeout_s`` at the override ``fb`` reports."""
        if timeout_s is not None:
            return MoveBudget(time.monotonic() + timeout_s, timeout_s, fb.speed_override)
        if fb.speed_override == 0 and not np.array_equal(q, fb.q_actual_rad):
            raise self._error(
                Kind.NO_SPEED,
                f"{self.where} reports a speed override of 0 % (IR32): the robot cannot move; raise the "
                "override on the robot controller, then send again",
            )
        seconds = move_timeout_s(fb.q_actual_rad, q, max(fb.speed_scale, 1e-3))
        return MoveBudget(time.monotonic() + seconds, seconds, fb.speed_override)

    def _check_deadline(self, budget: MoveBudget, what: str) -> None:
        if time.monotonic() > budget.deadline:
            raise self._error(
                Kind.TIMEOUT,
                f"{self.where}: {what} not finished within {budget.seconds:.2f} s (speed override "
                f"{budget.speed_override / 10:.1f} %)",
            )

    def _cancel_if(self, cancelled: Callable[[], bool], acked: int | None) -> None:
        if cancelled():
            try:
                self.stop()
            except PlcError as exc:  # the caller asked for a stop; say so even if this one failed
                log.warning("%s: controlled stop after cancel failed: %s", self.where, exc)
            raise MotionCancelled(self.address, acked or 0)

    def _wait_step(self, acked: int | None) -> Feedback:
        """One poll while waiting for arrival: read, check, then re-write the heartbeat (in that order, so a
        newer command from another PC, e.g. a stop, is seen before our older frame could overwrite it)."""
        fb = self._read()
        self._raise_fault(fb)
        if fb.ack_seq != acked:
            raise self._state_changed(fb, f"its ack_seq is {fb.ack_seq}, the move's target was cmd_seq {acked}")
        if fb.state == PlcState.HOLDING:
            raise self._error(Kind.HOLDING, f"{self.where} is holding: its watchdog saw a stale PC heartbeat", fb)
        if fb.state == PlcState.IDLE:
            raise self._state_changed(fb, "it holds without a target (state IDLE: a watchdog hold discarded it)")
        self._keepalive()
        return fb

    def stop(self, timeout_s: float = 0.5) -> Feedback:
        """Controlled stop: STOP with a fresh cmd_seq, so the PLC discards the latched target, the robot
        stops and holds, and the watchdog disarms. A faulted PLC has stopped the robot already: nothing is
        written. The connection stays open; a later send takes control again. Returns the read-back that
        acknowledges the stop (or shows the fault); PlcError when unreachable or not acknowledged within
        ``timeout_s``."""

        def attempt(_reconnects: int) -> Feedback:
            fb = self._read()
            if fb.faulted:
                return fb
            try:
                return self._command(fb.q_actual_rad, CommandBits.STOP, time.monotonic() + timeout_s)[1]
            except PlcError:
                if self.last_feedback is not None and self.last_feedback.faulted:
                    return self.last_feedback  # faulted while stopping: the fault has stopped the robot
                raise

        return self._with_reconnect(attempt)[0]

    def reset(self, timeout_s: float = 0.5) -> Feedback:
        """Clear a latched fault: RESET with a fresh cmd_seq; the robot holds its actual position."""

        def attempt(_reconnects: int) -> Feedback:
            fb = self._read()
            _, fb, _ = self._command(
                fb.q_actual_rad, CommandBits.RESET | CommandBits.ENABLE, time.monotonic() + timeout_s
            )
            if fb.faulted:
                raise self._error(Kind.FAULTED, f"{self.where} still faulted after reset: {fb.fault_text}", fb)
            return fb

        return self._with_reconnect(attempt)[0]
