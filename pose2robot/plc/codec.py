"""Pure register codec: joint vectors and handshake fields <-> the two blocks (docs/plc.md).

No I/O and no pymodbus here: words are plain ints 0..65535 in register order, as they travel on the wire.
float32 values are IEEE 754 big-endian with the high word first ("ABCD"), i.e. ``struct.pack('>f', x)``
split into two big-endian 16-bit words. The CRC is CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF, no
final xor) over the bytes of words 0..30, each word high byte first; HR31 holds the CRC as a plain 16-bit
value (not byte-swapped as in an RTU frame).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.errors import InvalidInput
from pose2robot.plc.registers import (
    HR_WORDS,
    IR_WORDS,
    N_JOINTS,
    SEQ_WINDOW,
    SPEED_OVERRIDE_FULL,
    CommandBits,
    FaultCode,
    HoldingRegister,
    InputRegister,
    PlcState,
    pack_fault,
    unpack_fault,
)
from pose2robot.twins.yumi.joints import YumiJoint

SEQ_MAX = 0xFFFF


def next_seq(seq: int) -> int:
    """Sequence number after ``seq``: 1, 2, ..., 65535, 1, ... (0 is reserved for "never written")."""
    return 1 if seq >= SEQ_MAX else seq + 1


def seq_ahead(seq: int, last: int, window: int = SEQ_WINDOW) -> bool:
    """Whether ``seq`` is a new command after ``last``: 1..``window`` ahead of it in uint16 arithmetic
    (``(seq - last) mod 2^16``; the skipped 0 makes 65535 -> 1 a distance of 2). ``last = 0`` (nothing
    processed since the PLC started) accepts any ``seq != 0``. Replays and older frames are not ahead."""
    if seq == 0:
        return False
    return last == 0 or 1 <= (seq - last) & 0xFFFF <= window


def crc16_modbus_bytes(data: bytes) -> int:
    """CRC-16/MODBUS of a byte string. Check value: b"123456789" -> 0x4B37."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def crc16_modbus(words: Sequence[int]) -> int:
    """CRC-16/MODBUS of 16-bit words, each fed high byte first (as they travel on the wire)."""
    return crc16_modbus_bytes(np.asarray(words, dtype=">u2").tobytes())


def floats_to_words(values: ArrayLike) -> list[int]:
    """(n,) floats -> 2n words, float32, high word first. Rounds to the nearest float32."""
    return [int(w) for w in np.asarray(values, dtype=">f4").view(">u2")]


def words_to_floats(words: Sequence[int]) -> np.ndarray:
    """2n words (high word first) -> (n,) float64 holding the exact float32 values."""
    with np.errstate(invalid="ignore"):  # a signalling-NaN bit pattern is a legal word pair, kept as NaN
        return np.asarray(words, dtype=">u2").view(">f4").astype(float)


def _as_q14(q_rad: ArrayLike, what: str) -> np.ndarray:
    q = np.array(q_rad, dtype=float)
    if q.shape != (N_JOINTS,):
        raise InvalidInput(f"{what} must have 14 values in YumiJoint order, got shape {q.shape}")
    q.setflags(write=False)
    return q


def _check_word(value: int, what: str) -> None:
    if not 0 <= int(value) <= 0xFFFF:
        raise InvalidInput(f"{what} must be a 16-bit word 0..65535, got {value}")


def _as_block(words: Sequence[int], n_words: int, what: str) -> list[int]:
    w = [int(x) for x in words]
    if len(w) != n_words or any(not 0 <= x <= 0xFFFF for x in w):
        raise InvalidInput(f"{what} must be {n_words} words 0..65535, got {len(w)} values")
    return w


@dataclass(frozen=True)
class Command:
    """One PC -> PLC frame. ``q_target_rad`` (14,) rad in YumiJoint order."""

    q_target_rad: np.ndarray
    cmd_seq: int
    bits: CommandBits
    pc_heartbeat: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_target_rad", _as_q14(self.q_target_rad, "q_target_rad"))
        _check_word(self.cmd_seq, "cmd_seq")
        _check_word(self.bits, "command bits")
        _check_word(self.pc_heartbeat, "pc_heartbeat")


@dataclass(frozen=True)
class ReceivedCommand:
    """A decoded holding-register block as the PLC sees it, with the CRC it carried and the one computed."""

    command: Command
    crc_received: int
    crc_computed: int

    @property
    def crc_ok(self) -> bool:
        return self.crc_received == self.crc_computed


def encode_command(cmd: Command) -> list[int]:
    """Command -> the 32 holding-register words (targets, seq, bits, heartbeat, CRC)."""
    words = floats_to_words(cmd.q_target_rad) + [cmd.cmd_seq, int(cmd.bits), cmd.pc_heartbeat]
    return words + [crc16_modbus(words)]


def decode_command(words: Sequence[int]) -> ReceivedCommand:
    """32 holding-register words -> the command they carry and both CRCs (checking is the caller's job)."""
    w = _as_block(words, HR_WORDS, "holding-register block")
    cmd = Command(
        q_target_rad=words_to_floats(w[HoldingRegister.TARGETS : HoldingRegister.CMD_SEQ]),
        cmd_seq=w[HoldingRegister.CMD_SEQ],
        bits=CommandBits(w[HoldingRegister.COMMAND_BITS]),
        pc_heartbeat=w[HoldingRegister.PC_HEARTBEAT],
    )
    return ReceivedCommand(cmd, w[HoldingRegister.CRC], crc16_modbus(w[: HoldingRegister.CRC]))


@dataclass(frozen=True)
class Feedback:
    """One PLC -> PC block. ``q_actual_rad`` (14,) rad in YumiJoint order; ``state`` one :class:`PlcState`;
    ``fault_code`` the low byte of IR31 (a :class:`FaultCode` value, kept as int so an unknown code from a
    real PLC still decodes), non-zero exactly when ``state`` is FAULTED; ``speed_override`` IR32 in 0.1 %
    of ABB's maximum axis speeds (1000 = full speed)."""

    q_actual_rad: np.ndarray
    ack_seq: int
    state: PlcState
    plc_heartbeat: int
    fault_code: int = FaultCode.NONE
    fault_joint: YumiJoint | None = None
    speed_override: int = SPEED_OVERRIDE_FULL

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_actual_rad", _as_q14(self.q_actual_rad, "q_actual_rad"))
        for name in ("ack_seq", "plc_heartbeat"):
            _check_word(getattr(self, name), name)
        try:
            object.__setattr__(self, "state", PlcState(int(self.state)))
        except ValueError:
            valid = ", ".join(f"{s.value} {s.name}" for s in PlcState)
            raise InvalidInput(f"state word (IR29) {int(self.state)} is not a state; valid: {valid}") from None
        if not 0 <= int(self.fault_code) <= 0xFF:
            raise InvalidInput(f"fault_code must be 0..255, got {self.fault_code}")
        if (self.state == PlcState.FAULTED) != bool(self.fault_code):
            raise InvalidInput(
                f"state {self.state.name} with fault code {int(self.fault_code)}: the state is FAULTED exactly "
                "when IR31 holds a fault code"
            )
        if not 0 <= int(self.speed_override) <= SPEED_OVERRIDE_FULL:
            raise InvalidInput(
                f"speed override (IR32) must be 0..{SPEED_OVERRIDE_FULL} (0.1 % units), got {self.speed_override}"
            )

    @property
    def faulted(self) -> bool:
        return self.state == PlcState.FAULTED

    @property
    def speed_scale(self) -> float:
        """The speed override as a fraction of ABB's maximum axis speeds (0..1)."""
        return int(self.speed_override) / SPEED_OVERRIDE_FULL

    @property
    def fault_text(self) -> str:
        text = FaultCode.describe(self.fault_code)
        return text if self.fault_joint is None else f"{text} ({self.fault_joint.urdf_name})"

    def fault_json(self) -> dict[str, Any] | None:
        """``None`` without a fault, else ``{"code", "name", "joint", "text"}``."""
        if not self.fault_code:
            return None
        code = int(self.fault_code)
        return {
            "code": code,
            "name": _fault_name(code),
            "joint": None if self.fault_joint is None else self.fault_joint.urdf_name,
            "text": self.fault_text,
        }

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view: actual joints by URDF name (rad), state name, speed override, fault."""
        return {
            "actual": {j.urdf_name: float(q) for j, q in zip(YumiJoint, self.q_actual_rad, strict=True)},
            "units": "rad",
            "state": self.state.name,
            "ack_seq": self.ack_seq,
            "plc_heartbeat": self.plc_heartbeat,
            "speed_override": self.speed_scale,
            "fault": self.fault_json(),
        }


def _fault_name(code: int) -> str | None:
    try:
        return FaultCode(code).name
    except ValueError:  # a real PLC's own code
        return None


def encode_feedback(fb: Feedback) -> list[int]:
    """Feedback -> the 33 input-register words."""
    fault_word = pack_fault(FaultCode.NONE, fb.fault_joint) | int(fb.fault_code)
    return floats_to_words(fb.q_actual_rad) + [
        fb.ack_seq,
        int(fb.state),
        fb.plc_heartbeat,
        fault_word,
        int(fb.speed_override),
    ]


def decode_feedback(words: Sequence[int]) -> Feedback:
    """33 input-register words -> Feedback (InvalidInput when a word breaks docs/plc.md)."""
    w = _as_block(words, IR_WORDS, "input-register block")
    code, joint = unpack_fault(w[InputRegister.FAULT_CODE])
    return Feedback(
        q_actual_rad=words_to_floats(w[InputRegister.ACTUALS : InputRegister.ACK_SEQ]),
        ack_seq=w[InputRegister.ACK_SEQ],
        state=w[InputRegister.STATE],  # type: ignore[arg-type]  # checked and converted in __post_init__
        plc_heartbeat=w[InputRegister.PLC_HEARTBEAT],
        fault_code=code,
        fault_joint=joint,
        speed_override=w[InputRegister.SPEED_OVERRIDE],
    )
