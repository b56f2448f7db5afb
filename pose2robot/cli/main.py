"""``pose2robot`` command line: one sub-command per module in this package.

Each command module defines ``register(subparsers)`` that adds its parser and sets ``func`` (a callable
taking the parsed namespace and returning an exit code). Errors of the project's family are printed as one
line on stderr and mapped to their exit code (2 bad input, 3 no person, 4 PLC); nothing else is caught, so a
real bug still shows its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from pose2robot.errors import Pose2RobotError

#: Modules under pose2robot.cli that provide sub-commands, in help order.
COMMAND_MODULES = (
    "map_cmd",
    "vision_cmds",
    "plc_cmds",
    "run_cmd",
    "serve_cmd",
    "view_cmd",
    "report_cmd",
    "robot_sim_cmd",
    "motion_cmds",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pose2robot", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"pose2robot.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s")
    try:
        return int(args.func(args) or 0)
    except Pose2RobotError as exc:
        print(f"pose2robot {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # e.g. `pose2robot map ... | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print(f"pose2robot {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
