"""``pose2robot robot-sim --robot inmoov|nao|yumi``: run a robot emulator in the foreground.

InMoov and NAO: the robot-PC line protocol (docs/robots.md) with the profile's limits, a velocity-limited
motion loop and a watchdog. YuMi: the PLC + YuMi Modbus emulator of ``pose2robot plc-sim`` (docs/plc.md).
"""

from __future__ import annotations

import argparse

from pose2robot.robots import ROBOTS, get_profile

DESCRIPTION = """\
Run a simulated robot on a TCP port, in the foreground until Ctrl-C: InMoov or NAO behind the robot-PC
line protocol (docs/robots.md), with the robot's joint limits, a speed-limited motion loop and a
watchdog that holds the robot when the PC falls silent; or YuMi behind the PLC's Modbus TCP registers (as
`pose2robot plc-sim`, docs/plc.md).

exit codes:
  0  stopped with Ctrl-C
  2  bad option (e.g. the port is in use)"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robot-sim", description=DESCRIPTION)
    p.add_argument("--robot", choices=ROBOTS, default="inmoov", help="which robot to emulate (default inmoov)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument(
        "--port", type=int, default=None, help="TCP port (default: inmoov 5800, nao 5810, yumi 5020 as plc-sim)"
    )
    p.add_argument("--rate-hz", type=float, default=100.0, help="motion loop rate (InMoov/NAO; default 100)")
    p.add_argument("--watchdog-s", type=float, default=0.5, help="hold after this much silence (default 0.5)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    profile = get_profile(args.robot)
    port = args.port if args.port is not None else profile.default_port
    if args.robot == "yumi":
        from pose2robot.plc.emulator import PlcEmulator

        print(f"PLC + YuMi emulator on {args.host}:{port} (Ctrl-C to stop)", flush=True)
        PlcEmulator(args.host, port).serve_forever()
        return 0
    from pose2robot.robots.link.emulator import RobotEmulator

    sim = RobotEmulator(profile, args.host, port, rate_hz=args.rate_hz, watchdog_s=args.watchdog_s)
    print(f"{profile.name} robot-PC emulator on {sim.host}:{sim.port} (Ctrl-C to stop)", flush=True)
    sim.serve_forever()
    return 0
