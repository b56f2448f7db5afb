"""The PLC side of the protocol as a pure scan function: holding-register block in, input-register block out.

``PlcLogic.scan(hr_words, now_s)`` is what one PLC scan does (docs/plc.md, "PLC scan"):

1. If the holding block changed since the last scan and ``cmd_seq != 0``: check the CRC (bad -> BAD_CRC
   fault); note a changed PC heartbeat; an unchanged ``cmd_seq`` carries only the heartbeat; a ``cmd_seq``
   that is not 1..SEQ_WINDOW ahead of the last one processed (uint16 arithmetic, ``codec.seq_ahead``) is a
   replayed or out-of-order frame: STALE_SEQ fault, nothing latched. A new ``cmd_seq`` is handled: RESET
   clears a fault and holds; while faulted nothing else is accepted; STOP and "enable off" hold and are
   acknowledged; an enable command is checked (``safety.check_target``) and either latched and acknowledged
   (``ack_seq = cmd_seq``) or refused with a latched fault (``ack_seq`` unchanged).
2. Watchdog, armed by the last accepted command having ENABLE without STOP: heartbeat older than
   ``watchdog_hold_s`` -> hold (latched target discarded, so only a fresh ``cmd_seq`` moves the robot
   again); older than ``watchdog_fault_s`` -> stop and latch WATCHDOG_TIMEOUT (RESET required).
3. Move the robot one scan toward the latched target; publish actuals, ack, the state (one
   :class:`PlcState`), heartbeat, fault and speed override.

Fault injection for tests (``Injection``) lives here too, because it changes what a scan does.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pose2robot.plc.codec import Command, Feedback, decode_command, encode_feedback, seq_ahead
from pose2robot.plc.registers import KNOWN_COMMAND_BITS, SPEED_OVERRIDE_FULL, CommandBits, FaultCode, PlcState
from pose2robot.plc.robot_sim import SimulatedYumi
from pose2robot.plc.safety import SafetyConfig, check_target
from pose2robot.twins.yumi.joints import YumiJoint

log = logging.getLogger(__name__)


@dataclass
class Injection:
    """Faults the emulator can be told to show. ``ack_delay_s``: a new cmd_seq is processed only after it
    has been in the registers this long (``inf`` = never acknowledged); ``reject_code``: refuse every enable
    command with this fault; ``stall_heartbeat``: freeze IR30."""

    ack_delay_s: float = 0.0
    reject_code: FaultCode | None = None
    stall_heartbeat: bool = False


class PlcLogic:
    """State of the emulated PLC program; call :meth:`scan` once per scan cycle with a monotonic clock."""

    def __init__(self, robot: SimulatedYumi, safety: SafetyConfig | None = None) -> None:
        self.robot = robot
        self.safety = safety or SafetyConfig()
        self.injection = Injection()
        self.target_rad: np.ndarray | None = None
        self.ack_seq = 0
        self.fault_code = FaultCode.NONE
        self.fault_joint: YumiJoint | None = None
        self.plc_heartbeat = 0
        self._last_words: tuple[int, ...] | None = None
        self._last_seq = 0
        self._pending_since: float | None = None
        self._armed = False
        self._hb_value: int | None = None
        self._hb_changed_s = 0.0
        self._last_scan_s: float | None = None
        self._scanned = False
        self._holding = False
        #: the most recent accepted commands, newest last (for tests and logs)
        self.accepted: deque[Command] = deque(maxlen=64)

    # ---- step 1: the holding block -------------------------------------------------------------------
    def _read_frame(self, words: tuple[int, ...], now_s: float) -> None:
        changed = words != self._last_words
        self._last_words = words
        rx = decode_command(words)
        cmd = rx.command
        if cmd.cmd_seq == 0:
            return
        if changed and not rx.crc_ok:
            self._fault(FaultCode.BAD_CRC, None, f"CRC {rx.crc_received:#06x} != computed {rx.crc_computed:#06x}")
            return
        if not rx.crc_ok:
            return
        if cmd.pc_heartbeat != self._hb_value:
            self._hb_value, self._hb_changed_s = cmd.pc_heartbeat, now_s
        if cmd.cmd_seq == self._last_seq:
            self._pending_since = None
            return
        if not seq_ahead(cmd.cmd_seq, self._last_seq):
            if changed:
                self._fault(FaultCode.STALE_SEQ, None, f"cmd_seq {cmd.cmd_seq} after {self._last_seq}")
            return
        if self._pending_since is None:
            self._pending_since = now_s
        if now_s - self._pending_since < self.injection.ack_delay_s:
            return
        self._pending_since = None
        self._last_seq = cmd.cmd_seq
        self._handle(cmd, now_s)

    def _handle(self, cmd: Command, now_s: float) -> None:
        if cmd.bits & CommandBits.RESET:
            if self.fault_code:
                log.info("reset: clearing fault %s", FaultCode(self.fault_code).name)
            self.fault_code, self.fault_joint = FaultCode.NONE, None
            self._accept(cmd, None, now_s)
            return
        if self.fault_code:
            return  # faulted: only RESET is accepted, nothing is acknowledged
        if int(cmd.bits) & ~int(KNOWN_COMMAND_BITS):
            self._fault(FaultCode.BAD_COMMAND_BITS, None, f"command bits {int(cmd.bits):#06x}")
        elif cmd.bits & CommandBits.STOP or not cmd.bits & CommandBits.ENABLE:
            self._accept(cmd, None, now_s)
        elif self.injection.reject_code is not None:
            self._fault(self.injection.reject_code, None, "injected rejection")
        elif (why := check_target(cmd.q_target_rad, self.robot.q_rad, self.safety)) is not None:
            self._fault(why.code, why.joint, why.message)
        else:
            self._accept(cmd, cmd.q_target_rad, now_s)

    def _accept(self, cmd: Command, target: np.ndarray | None, now_s: float) -> None:
        armed = bool(cmd.bits & CommandBits.ENABLE) and not cmd.bits & CommandBits.STOP  # STOP disarms
        if armed and not self._armed:
            self._hb_changed_s = now_s
        self._armed = armed
        self.target_rad = target
        self.ack_seq = cmd.cmd_seq
        self.accepted.append(cmd)

    def _fault(self, code: FaultCode, joint: YumiJoint | None, why: str) -> None:
        self.target_rad = None  # controlled stop: hold the actual position
        if self.fault_code == FaultCode.NONE:
            self.fault_code, self.fault_joint = code, joint
            log.warning("PLC fault %s: %s", FaultCode(code).name, why)

    # ---- step 2: watchdog ----------------------------------------------------------------------------
    def _watchdog(self, now_s: float) -> bool:
        """Return True while the heartbeat is stale beyond the hold time (WATCHDOG status bit)."""
        if not self._armed:
            return False
        age_s = now_s - self._hb_changed_s
        if age_s > self.safety.watchdog_fault_s:
            self._fault(FaultCode.WATCHDOG_TIMEOUT, None, f"PC heartbeat unchanged for {age_s:.3f} s")
            return True
        if age_s > self.safety.watchdog_hold_s:
            self.target_rad = None
            return True
        return False

    # ---- the scan ------------------------------------------------------------------------------------
    def scan(self, hr_words: Sequence[int], now_s: float) -> list[int]:
        """One PLC scan at monotonic time ``now_s`` (s); returns the 33 input-register words to publish.

        The robot first moves through the time since the last scan toward the target it had then; a command
        read in this scan acts from ``now_s`` on (before, a new target moved the robot for time that passed
        before it arrived: up to a scan period early, more when scans run late on a loaded machine)."""
        dt_s = 0.0 if self._last_scan_s is None else now_s - self._last_scan_s
        self._last_scan_s = now_s
        self.robot.step(self.target_rad, dt_s)
        self._read_frame(tuple(int(w) for w in hr_words), now_s)
        self._holding = self._watchdog(now_s)
        self._scanned = True
        if not self.injection.stall_heartbeat:
            self.plc_heartbeat = (self.plc_heartbeat + 1) & 0xFFFF
        return encode_feedback(self.feedback())

    def state(self) -> PlcState:
        """The one state the PLC publishes in IR29, in priority order: fault, watchdog hold, target."""
        if self.fault_code:
            return PlcState.FAULTED
        if not self._scanned:
            return PlcState.STARTING
        if self._holding:
            return PlcState.HOLDING
        if self.target_rad is None:
            return PlcState.IDLE
        if np.all(np.abs(self.target_rad - self.robot.q_rad) <= self.safety.at_target_tol_rad):
            return PlcState.AT_TARGET
        return PlcState.IN_MOTION

    def speed_override(self) -> int:
        """IR32: the robot's speed in 0.1 % of ABB's maximum axis speeds (at least 1 while it can move)."""
        return max(1, min(SPEED_OVERRIDE_FULL, round(self.robot.speed_scale * SPEED_OVERRIDE_FULL)))

    def feedback(self) -> Feedback:
        """The input block as the last scan left it."""
        return Feedback(
            self.robot.q_rad,
            self.ack_seq,
            self.state(),
            self.plc_heartbeat,
            self.fault_code,
            self.fault_joint,
            self.speed_override(),
        )
