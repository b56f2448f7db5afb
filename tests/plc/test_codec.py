"""Register codec: golden words (word order, CRC), float32 round trips, CRC against two independent CRCs."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymodbus.client.mixin import ModbusClientMixin
from pymodbus.framer.rtu import FramerRTU
from pyModbusTCP.utils import crc16 as pymodbustcp_crc16

from pose2robot.errors import InvalidInput
from pose2robot.plc.codec import (
    Command,
    Feedback,
    crc16_modbus,
    crc16_modbus_bytes,
    decode_command,
    decode_feedback,
    encode_command,
    encode_feedback,
    floats_to_words,
    next_seq,
    seq_ahead,
    words_to_floats,
)
from pose2robot.plc.registers import (
    SEQ_WINDOW,
    CommandBits,
    FaultCode,
    InputRegister,
    PlcState,
    pack_fault,
    unpack_fault,
)
from pose2robot.twins.yumi.joints import YumiJoint

from .helpers import GOLDEN_Q

# docs/plc.md, "Worked example": GOLDEN_Q, cmd_seq 1, ENABLE, PC heartbeat 1.
# Regenerate deliberately with: [hex(w) for w in encode_command(Command(GOLDEN_Q, 1, CommandBits.ENABLE, 1))]
GOLDEN_WORDS = [
    0x3FC9, 0x0FDB, 0xBDCC, 0xCCCD, 0x3F00, 0x0000, 0xBF80, 0x0000, 0x4000, 0x0000, 0x3E00, 0x0000,
    0xC020, 0x0000, 0xBFC9, 0x0FDB, 0x3DCC, 0xCCCD, 0x3F40, 0x0000, 0xBFC0, 0x0000, 0x3FA0, 0x0000,
    0x3FE0, 0x0000, 0x4060, 0x0000, 0x0001, 0x0001, 0x0001, 0x141B,
]  # fmt: skip

finite_f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


def test_golden_command_words():
    assert encode_command(Command(GOLDEN_Q, 1, CommandBits.ENABLE, 1)) == GOLDEN_WORDS
    # high word first: pi/2 as float32 is 0x3FC90FDB, -0.1 is 0xBDCCCCCD
    assert GOLDEN_WORDS[2 * YumiJoint.J1_L : 2 * YumiJoint.J1_L + 2] == [0x3FC9, 0x0FDB]
    assert GOLDEN_WORDS[2 * YumiJoint.J2_L : 2 * YumiJoint.J2_L + 2] == [0xBDCC, 0xCCCD]


def test_golden_decodes_back():
    rx = decode_command(GOLDEN_WORDS)
    assert rx.crc_ok and rx.command.cmd_seq == 1 and rx.command.bits == CommandBits.ENABLE
    np.testing.assert_array_equal(rx.command.q_target_rad, GOLDEN_Q.astype(np.float32))


def test_crc_check_value():
    assert crc16_modbus_bytes(b"123456789") == 0x4B37  # CRC-16/MODBUS catalogue check value


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 0xFFFF), min_size=1, max_size=40))
def test_crc_matches_independent_implementations(words):
    crc = crc16_modbus(words)
    data = struct.pack(f">{len(words)}H", *words)
    assert crc == pymodbustcp_crc16(data)
    # pymodbus returns the CRC byte-swapped, ready to append to an RTU frame low byte first
    assert FramerRTU.compute_CRC(data) == ((crc & 0xFF) << 8) | (crc >> 8)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite_f32, min_size=14, max_size=14))
def test_float_words_match_pymodbus_and_round_trip(values):
    words = floats_to_words(values)
    reference = []
    for v in values:
        reference += ModbusClientMixin.convert_to_registers(v, ModbusClientMixin.DATATYPE.FLOAT32, word_order="big")
    assert words == reference
    np.testing.assert_array_equal(words_to_floats(words), np.float32(values))


@settings(max_examples=40, deadline=None)
@given(st.lists(finite_f32, min_size=14, max_size=14), st.integers(1, 0xFFFF), st.integers(0, 7),
       st.integers(0, 0xFFFF))  # fmt: skip
def test_command_round_trip(values, seq, bits, hb):
    cmd = Command(np.array(values), seq, CommandBits(bits), hb)
    rx = decode_command(encode_command(cmd))
    assert rx.crc_ok
    assert (rx.command.cmd_seq, rx.command.bits, rx.command.pc_heartbeat) == (seq, bits, hb)
    np.testing.assert_array_equal(rx.command.q_target_rad, cmd.q_target_rad)


def test_every_single_bit_flip_breaks_the_crc():
    words = list(GOLDEN_WORDS)
    for i in range(32):
        for bit in range(16):
            corrupted = list(words)
            corrupted[i] ^= 1 << bit
            assert not decode_command(corrupted).crc_ok, (i, bit)


def test_feedback_round_trip():
    rng = np.random.default_rng(3)
    fb = Feedback(rng.uniform(-1, 1, 14).astype(np.float32), 65535, PlcState.FAULTED, 1234,
                  FaultCode.STEP_TOO_LARGE, YumiJoint.J6_R, speed_override=250)  # fmt: skip
    words = encode_feedback(fb)
    assert len(words) == 33 and words[InputRegister.STATE] == PlcState.FAULTED == 5
    assert words[31] == pack_fault(FaultCode.STEP_TOO_LARGE, YumiJoint.J6_R) == 0x0E04
    assert words[InputRegister.SPEED_OVERRIDE] == 250
    back = decode_feedback(words)
    np.testing.assert_array_equal(back.q_actual_rad, fb.q_actual_rad)
    assert (back.ack_seq, back.state, back.plc_heartbeat) == (65535, PlcState.FAULTED, 1234)
    assert (back.fault_code, back.fault_joint) == (FaultCode.STEP_TOO_LARGE, YumiJoint.J6_R)
    assert back.speed_scale == 0.25 and back.faulted
    assert "step limit" in back.fault_text and "yumi_joint_6_r" in back.fault_text
    assert back.as_dict()["state"] == "FAULTED" and back.as_dict()["fault"]["joint"] == "yumi_joint_6_r"


@pytest.mark.parametrize(
    "state, fault, speed, complaint",
    [
        (9, FaultCode.NONE, 1000, "not a state"),
        (int(PlcState.AT_TARGET), FaultCode.BAD_CRC, 1000, "FAULTED exactly"),  # a fault code without FAULTED
        (int(PlcState.FAULTED), FaultCode.NONE, 1000, "FAULTED exactly"),  # FAULTED without a code
        (int(PlcState.IDLE), FaultCode.NONE, 1001, "speed override"),
    ],
)
def test_feedback_words_that_break_the_spec_are_named(state, fault, speed, complaint):
    words = encode_feedback(Feedback(np.zeros(14), 1, PlcState.IDLE, 1))
    words[InputRegister.STATE], words[InputRegister.FAULT_CODE], words[InputRegister.SPEED_OVERRIDE] = (
        state,
        fault,
        speed,
    )
    with pytest.raises(InvalidInput, match=complaint):
        decode_feedback(words)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 0xFFFF), st.integers(1, SEQ_WINDOW - 1))  # - 1: a wrap skips 0, one step more
def test_seq_ahead_accepts_the_window_and_refuses_replays(last, k):
    seq = last
    for _ in range(k):  # k commands later, counting as the PC does (1..65535, 0 skipped)
        seq = next_seq(seq)
    assert seq_ahead(seq, last)
    assert not seq_ahead(last, seq)  # going back is never "ahead" (the replayed frame)
    assert not seq_ahead(last, last)  # unchanged: a heartbeat frame, not a new command
    far = (last + SEQ_WINDOW + 1) & 0xFFFF
    assert far == 0 or not seq_ahead(far, last)  # one beyond the window


def test_seq_ahead_edges():
    assert seq_ahead(1, 65535) and seq_ahead(2, 65535)  # the wrap: 65535 -> 1 is a distance of 2
    assert seq_ahead(41, 0)  # nothing processed since the PLC started: any first cmd_seq
    assert not seq_ahead(0, 5) and not seq_ahead(1, 2)


def test_unknown_fault_code_still_decodes():
    assert unpack_fault(0x00FE) == (0xFE, None)
    assert "unknown fault code 254" in FaultCode.describe(0xFE)


def test_seq_wraps_to_one_never_zero():
    assert next_seq(0) == 1 and next_seq(1) == 2 and next_seq(65535) == 1


@pytest.mark.parametrize(
    "kwargs",
    [dict(q_target_rad=np.zeros(13)), dict(cmd_seq=70000), dict(pc_heartbeat=-1)],
)
def test_command_rejects_bad_fields(kwargs):
    args = dict(q_target_rad=np.zeros(14), cmd_seq=1, bits=CommandBits.ENABLE, pc_heartbeat=0) | kwargs
    with pytest.raises(InvalidInput):
        Command(**args)


def test_decode_rejects_wrong_block_length():
    with pytest.raises(InvalidInput, match="32 words"):
        decode_command(GOLDEN_WORDS[:31])
    with pytest.raises(InvalidInput, match="33 words"):
        decode_feedback([0] * 32)
