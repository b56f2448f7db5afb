"""Fixtures of the service tests: images, the fake estimator, the app with and without the PLC emulator."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.plc.emulator import PlcEmulator

from .helpers import FakeEstimator, encode, make_client


@pytest.fixture
def photo_jpg() -> bytes:
    """A 96x128 noisy (not blank) JPEG."""
    rng = np.random.default_rng(1)
    return encode(rng.integers(0, 255, (128, 96, 3), dtype=np.uint8))


@pytest.fixture
def blank_png() -> bytes:
    return encode(np.full((120, 160, 3), 128, np.uint8), ".png")


@pytest.fixture
def estimator() -> FakeEstimator:
    return FakeEstimator()


@pytest.fixture
def sim():
    with PlcEmulator(port=0) as emulator:
        yield emulator


@pytest.fixture
def client(estimator):
    """App with the fake estimator and a token, no PLC."""
    with make_client(estimator) as c:
        yield c


@pytest.fixture
def robot_client(estimator, sim):
    """App with the fake estimator, a token and the PLC emulator."""
    with make_client(estimator, plc=("127.0.0.1", sim.port)) as c:
        yield c
