"""The ``pose2robot`` command line: teach a robot by showing it a person.

Each command module under ``pose2robot.cli`` defines ``register(subparsers)`` that adds its parsers (with
their ``description``) and sets ``func`` (a callable taking the parsed namespace and returning an exit
code). The one-line summaries that ``pose2robot --help`` lists live here, in :data:`COMMANDS`, so that the
top-level help and a command's own start import only that command's module: ``pose2robot --help`` imports
no command module at all, ``pose2robot map`` never imports torch. Errors of the project's family are printed
as one line on stderr and mapped to their exit code (:data:`EXIT_CODES`); nothing else is caught, so a real
bug still shows its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

from pose2robot.errors import Pose2RobotError

log = logging.getLogger("pose2robot")


@dataclass(frozen=True)
class Command:
    module: str  # under pose2robot.cli
    summary: str  # the line in `pose2robot --help`


#: Every sub-command, in help order: its module and its one-line summary.
COMMANDS: dict[str, Command] = {
    "map": Command("map_cmd", "a pose (skeleton JSON) -> robot joint targets + accuracy"),
    "estimate": Command("vision_cmds", "photo -> the person's 3D skeleton (JSON for `map`)"),
    "run": Command("run_cmd", "photo -> robot: estimate, map, send the targets to the PLC"),
    "send": Command("plc_cmds", "send one set of YuMi joint targets to the PLC, read back"),
    "stop": Command("plc_cmds", "controlled stop: the robot holds where it is"),
    "reset": Command("plc_cmds", "clear a latched PLC fault (after fixing its cause)"),
    "plc-sim": Command("plc_cmds", "simulated PLC + YuMi on this computer (port 5020)"),
    "robot-sim": Command("robot_sim_cmd", "simulated robot (InMoov, NAO or YuMi) on a TCP port"),
    "serve": Command("serve_cmd", "operator web page and HTTP API (upload, edit, robot control)"),
    "view": Command("view_cmd", "3D browser view of the person's twin and the robot twin"),
    "report": Command("report_cmd", "accuracy report (HTML + JSON) of a photo, skeleton or folder"),
    "bvh-send": Command("motion_cmds", "play a motion-capture file (BVH) over TCP like a live system"),
    "stream": Command("motion_cmds", "live teaching: mocap or video -> smooth, limited robot motion"),
    "record": Command("motion_cmds", "record a demonstration (joint angles over time) to JSON"),
    "fit": Command("motion_cmds", "fit smooth time functions to a recorded demonstration"),
    "optimise": Command("motion_cmds", "make a taught motion faster within the robot's limits"),
    "play": Command("motion_cmds", "play an optimised motion on the robot via the PLC, timed"),
    "train": Command("vision_cmds", "fine-tune the BlazePose pose network (developers; needs LSPET)"),
    "evaluate": Command("vision_cmds", "measure the pose network's accuracy and speed (developers)"),
}

#: Commands that were removed: what ``pose2robot COMMAND`` says instead of argparse's "invalid choice" (exit 2).
REMOVED_COMMANDS: dict[str, str] = {
    "train-lifter": "removed with PoseNet's training (issue 12): the posenet backend's lifter stays at its shipped "
    "weights (weights/posenet.pt; provenance in weights/README.md); `pose2robot train` fine-tunes BlazePose",
}

#: The exit codes every command uses (errors.py maps each error type to one).
EXIT_CODES = {
    0: "success",
    1: "a bug in pose2robot (please report the traceback)",
    2: "bad input: a file, option or value is wrong (the message names it and what would be valid)",
    3: "no person found in the photo",
    4: "robot link: PLC unreachable, not acknowledging, faulted, or the move did not finish",
    5: "the pose is uncertain and was not sent (the reasons are named; `run --confirm-uncertain` sends it)",
    130: "interrupted (Ctrl-C)",
}

DESCRIPTION = """\
Teach an ABB YuMi (or an InMoov / NAO) by showing it a person. A photo (or motion capture) of the
person gives a 3D skeleton; the skeleton corrects a human digital twin whose arms are mapped onto the
robot twin; the robot's joint targets, always within its joint limits, go to the robot cell's PLC over
Modbus TCP. Try it without hardware: `pose2robot plc-sim` simulates the PLC and the robot.

Run `pose2robot COMMAND --help` for what a command needs and prints."""

EPILOG = "exit codes (every command):\n" + "\n".join(f"  {code:<4} {text}" for code, text in EXIT_CODES.items())


class _SummarisedSubparsers:
    """The sub-parser action as a command module sees it: ``add_parser`` with the summary of :data:`COMMANDS`."""

    def __init__(self, action: argparse._SubParsersAction) -> None:
        self._action = action

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        kwargs["help"] = COMMANDS[name].summary
        if "\n" in kwargs.get("description", ""):  # laid out by its author (exit-code tables): keep as written
            kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        return cast(argparse.ArgumentParser, self._action.add_parser(name, **kwargs))


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser with the modules of ``commands`` imported (all of them when None); every other command
    is listed with its summary only."""
    parser = argparse.ArgumentParser(
        prog="pose2robot",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log each stage and its duration to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    wanted = list(COMMANDS) if commands is None else [c for c in commands if c in COMMANDS]
    modules = list(dict.fromkeys(COMMANDS[c].module for c in wanted))
    for name in modules:
        importlib.import_module(f"pose2robot.cli.{name}").register(_SummarisedSubparsers(sub))
    for name, command in COMMANDS.items():
        if command.module not in modules:
            sub.add_parser(name, help=command.summary, add_help=False)
    # argparse lists choices in the order they were added; keep the order of COMMANDS
    order = {name: k for k, name in enumerate(COMMANDS)}
    sub._choices_actions.sort(key=lambda a: order.get(a.dest, len(order)))
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The sub-command named in ``argv`` (the first word that is not an option), if any."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    start = time.perf_counter()
    command = _command_of(argv)
    if command in REMOVED_COMMANDS:
        print(f"pose2robot {command}: error: {REMOVED_COMMANDS[command]}", file=sys.stderr)
        return 2
    parser = build_parser([command] if command else [])
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(asctime)s.%(msecs)03d %(levelname)s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
    )
    log.info("%s: parsed the command line in %.2f s (imports included)", args.command, time.perf_counter() - start)
    try:
        code = int(args.func(args) or 0)
    except Pose2RobotError as exc:
        print(f"pose2robot {args.command}: error: {_cli_message(exc, args)}", file=sys.stderr)
        code = exc.exit_code
    except BrokenPipeError:  # e.g. `pose2robot map ... | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print(f"pose2robot {args.command}: interrupted", file=sys.stderr)
        return 130
    log.info("%s: exit %d after %.2f s", args.command, code, time.perf_counter() - start)
    return code


def _cli_message(exc: Pose2RobotError, args: argparse.Namespace) -> str:
    """The error's message, with a latched PLC fault's remedy phrased as this command line's option."""
    from pose2robot.errors import PlcError, PlcErrorKind

    if not isinstance(exc, PlcError) or exc.kind != PlcErrorKind.FAULTED or exc.fault_code is None:
        return str(exc)
    from pose2robot.plc.registers import FaultCode

    joint = f" ({exc.fault_joint})" if exc.fault_joint else ""
    what = f"PLC {exc.address} is faulted: {FaultCode.describe(exc.fault_code)}{joint} (code {exc.fault_code})"
    if getattr(args, "reset", False) or args.command == "reset":
        return f"{what}; it is still faulted after --reset: fix the cause at the cell first"
    if args.command == "send":
        return f"{what}; add --reset to clear the fault before sending"
    return f"{what}; fix the cause, then clear it with `pose2robot reset --plc {exc.address}`"


if __name__ == "__main__":
    sys.exit(main())
