"""The PLC side of the protocol as a pure scan function: holding-register block in, input-register block out.

``PlcLogic.scan(hr_words, now_s)`` is what one PLC scan does (docs/plc.md, "PLC scan"):

1. If the holding block changed since the last scan and ``cmd_seq != 0``: check the CRC (bad -> BAD_CRC
   fault); note a changed PC heartbeat; if ``cmd_seq`` differs from the last one processed, handle the
   command. RESET clears a fault and holds; while faulted nothing else is accepted; STOP and "enable off"
   hold and are acknowledged; an enable command is checked (``safety.check_target``) and either latched and
   acknowledged (``ack_seq = cmd_seq``) or refused with a latched fault (``ack_seq`` unchanged).
2. Watchdog, armed by the last accepted command having ENABLE without STOP: heartbeat older than
   ``watchdog_hold_s`` -> hold (latched target discarded, so only a fresh ``cmd_seq`` moves the robot
   again); older than ``watchdog_fault_s`` -> stop and latch WATCHDOG_TIMEOUT (RESET required).
3. Move the robot one scan toward the latched target; publish actuals, ack, status, heartbeat, fault.

Fault injection for tests (``Injection``) lives here too, because it changes what a scan does.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pose2robot.plc.codec import Command, Feedback, decode_command, encode_feedback
from pose2robot.plc.registers import KNOWN_COMMAND_BITS, CommandBits, FaultCode, StatusBits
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
        """One PLC scan at monotonic time ``now_s`` (s); returns the 32 input-register words to publish."""
        self._read_frame(tuple(int(w) for w in hr_words), now_s)
        stale = self._watchdog(now_s)
        dt_s = 0.0 if self._last_scan_s is None else now_s - self._last_scan_s
        self._last_scan_s = now_s
        moved = self.robot.step(self.target_rad, dt_s)
        if not self.injection.stall_heartbeat:
            self.plc_heartbeat = (self.plc_heartbeat + 1) & 0xFFFF
        return encode_feedback(self.feedback(moved, stale))

    def feedback(self, moved: bool = False, stale: bool = False) -> Feedback:
        q = self.robot.q_rad
        status = StatusBits(0)
        if self.fault_code:
            status |= StatusBits.FAULT
        elif not stale:
            status |= StatusBits.READY
        if moved:
            status |= StatusBits.IN_MOTION
        if self.target_rad is not None and np.all(np.abs(self.target_rad - q) <= self.safety.at_target_tol_rad):
            status |= StatusBits.AT_TARGET
        if stale:
            status |= StatusBits.WATCHDOG
        return Feedback(q, self.ack_seq, status, self.plc_heartbeat, self.fault_code, self.fault_joint)
