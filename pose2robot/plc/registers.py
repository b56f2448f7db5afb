"""The PC <-> PLC register map: layout, bit meanings, fault codes and addressing (docs/plc.md).

Two blocks, 0-based addresses relative to a configurable base:

* 32 holding registers (PC -> PLC, one FC16 write per cycle): 14 float32 joint targets (28 words, high word
  first), ``cmd_seq``, command bits, PC heartbeat, CRC-16/MODBUS over the 31 words before it;
* 33 input registers (PLC -> PC, read with FC4): 14 float32 actual positions, ``ack_seq``, the state word
  (one :class:`PlcState`), PLC heartbeat, fault code, speed override.

Joint order in both blocks is :class:`~pose2robot.twins.yumi.joints.YumiJoint` (canonical) order.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, IntFlag

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import YumiJoint

#: Words per float32 value and number of joints carried.
WORDS_PER_FLOAT = 2
N_JOINTS = len(YumiJoint)
#: Registers in the holding block (PC -> PLC) and in the input block (PLC -> PC).
HR_WORDS = 32
IR_WORDS = 33
#: cmd_seq acceptance window: a new cmd_seq is accepted only 1..SEQ_WINDOW ahead of the last one the PLC
#: processed, counted in uint16 arithmetic (mod 2^16); anything else is a stale or replayed frame.
SEQ_WINDOW = 256
#: IR32 unit: the speed override is published in 0.1 % of ABB's maximum axis speeds (1000 = full speed).
SPEED_OVERRIDE_FULL = 1000


class HoldingRegister(IntEnum):
    """Offsets inside the holding-register block (PC -> PLC)."""

    TARGETS = 0  #: 28 words: 14 float32 joint targets, rad, high word first
    CMD_SEQ = 28  #: 1..65535, wraps to 1; 0 = never written
    COMMAND_BITS = 29  #: :class:`CommandBits`
    PC_HEARTBEAT = 30  #: changes with every frame the PC writes
    CRC = 31  #: CRC-16/MODBUS over words 0..30


class InputRegister(IntEnum):
    """Offsets inside the input-register block (PLC -> PC)."""

    ACTUALS = 0  #: 28 words: 14 float32 actual joint positions, rad, high word first
    ACK_SEQ = 28  #: cmd_seq of the last command the PLC accepted (0 = none yet)
    STATE = 29  #: :class:`PlcState`, exactly one value
    PLC_HEARTBEAT = 30  #: incremented by every PLC scan
    FAULT_CODE = 31  #: low byte :class:`FaultCode`, high byte 1-based joint number (0 = not joint-specific)
    SPEED_OVERRIDE = 32  #: robot speed as 0..1000 = 0..100.0 % of ABB's maximum axis speeds


class CommandBits(IntFlag):
    """HR29. Evaluated only together with a new ``cmd_seq``."""

    ENABLE = 1 << 0  #: motion command: latch the targets; arms the PC-heartbeat watchdog
    STOP = 1 << 1  #: controlled stop, discard the latched target
    RESET = 1 << 2  #: acknowledge and clear a latched fault; robot holds actual position


KNOWN_COMMAND_BITS = CommandBits.ENABLE | CommandBits.STOP | CommandBits.RESET


class PlcState(IntEnum):
    """IR29: what the PLC is doing, one value at a time (docs/plc.md, "State word").

    ``FAULTED`` if and only if IR31 holds a fault code; the code says which fault."""

    STARTING = 0  #: the PLC program has not published a scan yet (power-up)
    IDLE = 1  #: no target latched, robot holds its actual position; a motion command is accepted
    IN_MOTION = 2  #: a target is latched and the robot is moving to it
    AT_TARGET = 3  #: a target is latched and every axis is within tolerance of it
    HOLDING = 4  #: PC heartbeat stale beyond the hold time: target discarded, robot holds (watchdog)
    FAULTED = 5  #: a fault is latched (IR31); robot stopped; only a RESET command is accepted

    @property
    def accepts_motion(self) -> bool:
        """Whether a new motion command (with a changed heartbeat) would be accepted in this state."""
        return self in (PlcState.IDLE, PlcState.IN_MOTION, PlcState.AT_TARGET, PlcState.HOLDING)


class FaultCode(IntEnum):
    """Low byte of IR31."""

    NONE = 0
    BAD_CRC = 1
    NON_FINITE_TARGET = 2
    TARGET_OUT_OF_LIMITS = 3
    STEP_TOO_LARGE = 4
    WATCHDOG_TIMEOUT = 5
    BAD_COMMAND_BITS = 6
    ROBOT_FAULT = 7
    STALE_SEQ = 8

    @staticmethod
    def describe(code: int) -> str:
        """Human-readable meaning of a fault-code low byte (unknown codes are named as such)."""
        return _FAULT_TEXT.get(code, f"unknown fault code {code} (valid: {sorted(_FAULT_TEXT)})")


_FAULT_TEXT: dict[int, str] = {
    FaultCode.NONE: "no fault",
    FaultCode.BAD_CRC: "CRC-16/MODBUS of HR0-30 did not match HR31 (corrupted or torn frame)",
    FaultCode.NON_FINITE_TARGET: "a joint target was NaN or infinite",
    FaultCode.TARGET_OUT_OF_LIMITS: "a joint target was outside ABB's axis range",
    FaultCode.STEP_TOO_LARGE: "a joint target was further from the actual position than the step limit",
    FaultCode.WATCHDOG_TIMEOUT: "the PC heartbeat (HR30) stopped changing for longer than the fault time",
    FaultCode.BAD_COMMAND_BITS: "HR29 had bits set that are not enable/stop/reset",
    FaultCode.ROBOT_FAULT: "the robot controller reported a fault (drives off, emergency stop, collision)",
    FaultCode.STALE_SEQ: (
        f"cmd_seq was not 1..{SEQ_WINDOW} ahead of the last one processed (a replayed or out-of-order frame, "
        "or a second writer)"
    ),
}


def pack_fault(code: FaultCode, joint: YumiJoint | None = None) -> int:
    """IR31 word: fault code in the low byte, 1-based canonical joint number in the high byte."""
    return int(code) | ((0 if joint is None else int(joint) + 1) << 8)


def unpack_fault(word: int) -> tuple[int, YumiJoint | None]:
    """Inverse of :func:`pack_fault`: (code low byte, joint or None). A joint byte > 14 reads as None."""
    code, joint_no = word & 0xFF, (word >> 8) & 0xFF
    joint = YumiJoint(joint_no - 1) if 1 <= joint_no <= N_JOINTS else None
    return code, joint


@dataclass(frozen=True)
class RegisterMap:
    """Where the two blocks live on the PLC: Modbus unit id and 0-based base addresses."""

    unit_id: int = 1
    hr_base: int = 0
    ir_base: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.unit_id <= 255:
            raise InvalidInput(f"Modbus unit id must be 0..255, got {self.unit_id}")
        for name, words in (("hr_base", HR_WORDS), ("ir_base", IR_WORDS)):
            base = getattr(self, name)
            if not 0 <= base <= 0xFFFF - words + 1:
                raise InvalidInput(f"{name} must be 0..{0xFFFF - words + 1}, got {base}")
