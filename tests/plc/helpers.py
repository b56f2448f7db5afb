"""Helpers shared by the PLC tests."""

from __future__ import annotations

import numpy as np

from pose2robot.plc.codec import Command, encode_command
from pose2robot.plc.registers import CommandBits
from pose2robot.plc.safety import SafetyConfig

#: Watchdog timings short enough for tests, same proportions as the defaults.
FAST_WATCHDOG = SafetyConfig(watchdog_hold_s=0.08, watchdog_fault_s=0.3)

#: The golden pose of docs/plc.md's worked example (YumiJoint order, rad).
GOLDEN_Q = np.array([np.pi / 2, -0.1, 0.5, -1.0, 2.0, 0.125, -2.5, -np.pi / 2, 0.1, 0.75, -1.5, 1.25, 1.75, 3.5])


def frame(q, seq: int, bits: CommandBits = CommandBits.ENABLE, hb: int | None = None) -> list[int]:
    """Holding-register words of one command (heartbeat defaults to the seq)."""
    return encode_command(Command(np.asarray(q, float), seq, bits, seq if hb is None else hb))


def wait_until(predicate, timeout_s: float = 1.0, poll_s: float = 0.002) -> bool:
    """Poll ``predicate()`` until it is true (returns True) or ``timeout_s`` passes (returns False)."""
    import time

    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll_s)
    return True
