"""Interoperability with an independent Modbus implementation (pyModbusTCP), both directions, on loopback.

Nothing here uses our codec to produce the independent side's words: pyModbusTCP's own IEEE-754 and CRC-16
helpers encode and decode, so a word-order or CRC mistake on our side cannot cancel out.
"""

from __future__ import annotations

import socket
import struct
import time

import numpy as np
import pytest
from pyModbusTCP import utils
from pyModbusTCP.client import ModbusClient
from pyModbusTCP.server import DataBank, ModbusServer

from pose2robot.plc.client import PlcClient
from pose2robot.plc.emulator import PlcEmulator

from .helpers import GOLDEN_Q


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ieee_words(values) -> list[int]:
    return utils.long_list_to_word([utils.encode_ieee(float(v)) for v in values], big_endian=True)


def ieee_floats(words) -> np.ndarray:
    return np.array([utils.decode_ieee(x) for x in utils.word_list_to_long(list(words), big_endian=True)])


class EchoPlc(DataBank):
    """A minimal PLC on pyModbusTCP's data bank: every full-block write is 'reached' at once and acked
    (state 3 = AT_TARGET, no fault, speed override 1000 = 100 %)."""

    def __init__(self) -> None:
        super().__init__()
        self.frames: list[list[int]] = []
        self.heartbeat = 0

    def set_holding_registers(self, address, word_list, srv_info=None):
        ok = super().set_holding_registers(address, word_list, srv_info)
        if ok and srv_info is not None and address == 0 and len(word_list) == 32:
            words = [int(w) for w in word_list]
            self.frames.append(words)
            self.heartbeat += 1
            crc_ok = utils.crc16(struct.pack(">31H", *words[:31])) == words[31]
            self.set_input_registers(0, words[:28] + [words[28] if crc_ok else 0, 3, self.heartbeat, 0, 1000])
        return ok


@pytest.fixture
def echo_server():
    bank = EchoPlc()
    server = ModbusServer("127.0.0.1", free_port(), no_block=True, data_bank=bank)
    server.start()
    yield server, bank
    server.stop()


def test_our_client_against_pymodbustcp_server(echo_server):
    server, bank = echo_server
    q = GOLDEN_Q / 10  # within one step limit of the echo server's initial all-zero "actual"
    with PlcClient("127.0.0.1", server.port) as plc:
        result = plc.send_targets(q)
        stored = bank.get_holding_registers(0, 32)
    assert result.ack_seq == result.cmd_seq  # the independent server validated our CRC and echoed cmd_seq
    assert stored == bank.frames[-2]  # word for word what we wrote (the last frame is close()'s release)
    np.testing.assert_array_equal(ieee_floats(stored[:28]), np.float32(q))
    assert stored[28] == result.cmd_seq and stored[29] == 1  # cmd_seq, ENABLE
    assert stored[31] == utils.crc16(struct.pack(">31H", *stored[:31]))
    np.testing.assert_array_equal(result.q_actual_rad, np.float32(q))


def test_pymodbustcp_client_against_our_emulator():
    with PlcEmulator(port=0, q_initial_rad=GOLDEN_Q) as sim:
        client = ModbusClient(host="127.0.0.1", port=sim.port, unit_id=1, timeout=1.0)
        try:
            time.sleep(0.01)
            ir = client.read_input_registers(0, 33)
            assert ir is not None, client.last_error_as_txt
            np.testing.assert_array_equal(ieee_floats(ir[:28]), np.float32(GOLDEN_Q))
            assert (ir[29], ir[31], ir[32]) == (1, 0, 1000)  # IDLE, no fault, speed override 100 %

            target = GOLDEN_Q + 0.05
            words = ieee_words(target) + [41, 0b001, 1]
            words.append(utils.crc16(struct.pack(">31H", *words)))
            assert client.write_multiple_registers(0, words), client.last_error_as_txt
            deadline = time.monotonic() + 1.0
            while (ir := client.read_input_registers(0, 33))[28] != 41 and time.monotonic() < deadline:
                time.sleep(0.002)
            assert ir[28] == 41 and ir[31] == 0 and ir[29] in (2, 3)  # acknowledged, no fault, IN_MOTION/AT_TARGET
            np.testing.assert_array_equal(sim.logic.accepted[-1].q_target_rad, np.float32(target))
            assert client.read_holding_registers(0, 32) == words
        finally:
            client.close()
