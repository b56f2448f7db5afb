"""Shared fixtures: an in-process PLC emulator on a free loopback port, a connected client, raw frames."""

from __future__ import annotations

import pytest
from pymodbus.client import ModbusTcpClient

from pose2robot.plc.client import PlcClient
from pose2robot.plc.emulator import PlcEmulator


@pytest.fixture
def sim():
    with PlcEmulator(port=0) as emulator:
        yield emulator


@pytest.fixture
def plc(sim):
    with PlcClient("127.0.0.1", sim.port) as client:
        yield client


@pytest.fixture
def raw(sim):
    """A plain pymodbus client on the emulator, for writing frames our PlcClient would refuse to send."""
    client = ModbusTcpClient("127.0.0.1", port=sim.port, retries=0, timeout=1.0)
    assert client.connect()
    yield client
    client.close()
