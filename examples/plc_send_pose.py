"""Send a YuMi pose to a PLC over Modbus TCP and print the read-back.

.venv/bin/python examples/plc_send_pose.py                    # against an in-process emulator
.venv/bin/python examples/plc_send_pose.py --plc 127.0.0.1:5020  # against `pose2robot plc-sim` or a PLC
"""

from __future__ import annotations

import argparse
import contextlib
import logging

import numpy as np

from pose2robot.plc.client import PlcClient
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

#: Both arms raised to the side, elbows bent (deg, YumiJoint order).
POSE_DEG = [40, -70, 25, 15, 60, 30, -20, -40, -70, -25, 15, -60, 30, 20]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plc", help="HOST:PORT (default: start an emulator in this process)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    with contextlib.ExitStack() as stack:
        if args.plc:
            host, port = args.plc.rsplit(":", 1)
        else:
            sim = stack.enter_context(PlcEmulator(port=0))
            host, port = sim.host, sim.port
        plc = stack.enter_context(PlcClient(host, int(port)))
        result = plc.move_to(np.deg2rad(POSE_DEG))  # far move: streamed in step-limited commands
        logging.info("delivered cmd_seq %d, state %s, %d reconnects", result.cmd_seq, result.state.name,
                     result.reconnects)  # fmt: skip
        for name, q in zip(URDF_JOINT_NAMES, result.q_actual_rad, strict=True):
            logging.info("  %-14s %8.3f°", name, np.rad2deg(q))


if __name__ == "__main__":
    main()
