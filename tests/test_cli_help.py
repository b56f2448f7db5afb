"""``pose2robot --help`` and every command's help (issue 13 item 13): written for a robot-cell engineer.

Pinned: the top-level text is not developer text; every summary is one whole line; every command has a
description that states its exit codes; every option has help; ``-v`` logs the stages; the PLC commands
default to the port ``plc-sim`` listens on; a latched fault names the command line's remedy.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re

import pytest

from pose2robot.cli import main as cli
from pose2robot.cli.main import COMMANDS, build_parser, main
from pose2robot.errors import PlcError, PlcErrorKind


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    [action] = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_the_table_lists_exactly_the_commands_the_modules_register() -> None:
    registered: dict[str, str] = {}
    for module in dict.fromkeys(c.module for c in COMMANDS.values()):
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(f"pose2robot.cli.{module}").register(cli._SummarisedSubparsers(sub))
        registered.update(dict.fromkeys(sub.choices, module))
    assert registered == {name: c.module for name, c in COMMANDS.items()}


def test_top_level_help_is_for_the_user(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "``" not in out and "sub-command per module" not in out
    assert "exit codes" in out and "plc-sim" in out
    for name, command in COMMANDS.items():
        assert command.summary.split()[0] in out, name
        assert len(command.summary) <= 62 and command.summary.count("(") == command.summary.count(")")


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_has_a_description_with_exit_codes_and_help_for_every_option(name: str) -> None:
    parser = _subparsers()[name]
    assert parser.description and len(parser.description) > 80, name
    assert re.search(r"exit (codes|0)", parser.description, re.I), name
    for action in parser._actions:
        if not isinstance(action, argparse._HelpAction):
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"


def test_plc_commands_default_to_the_port_plc_sim_listens_on() -> None:
    parsers = _subparsers()
    sim_port = parsers["plc-sim"].parse_args([]).port
    assert sim_port == 5020
    for name, argv in (("send", ["--joints", "x.json"]), ("stop", []), ("reset", [])):
        assert parsers[name].parse_args(argv).plc == f"127.0.0.1:{sim_port}", name
    # run and robot-sim depend on --robot: without an address they use the robot's own port (YuMi: plc-sim's)
    from pose2robot.robots import get_profile

    assert parsers["run"].parse_args(["photo.jpg"]).plc is None
    assert get_profile("yumi").default_port == sim_port


def test_verbose_logs_each_stage_with_its_time(tmp_path, caplog: pytest.LogCaptureFixture) -> None:  # noqa: ANN001
    from pathlib import Path

    lines = Path(__file__).parent.joinpath("data", "mocap_skeletons_cmu.jsonl").read_text().splitlines()[:3]
    path = tmp_path / "three.jsonl"
    path.write_text("\n".join(lines) + "\n")
    with caplog.at_level(logging.INFO):
        assert main(["-v", "map", "--skeleton", str(path)]) == 0
    text = caplog.text
    assert "map: 3 skeleton(s) in" in text and "ms each" in text and "exit 0 after" in text


@pytest.mark.parametrize(
    ("command", "reset", "remedy"),
    [
        ("send", False, "add --reset"),
        ("send", True, "still faulted after --reset"),
        ("run", False, "`pose2robot reset --plc 127.0.0.1:5020`"),
        ("play", False, "`pose2robot reset --plc 127.0.0.1:5020`"),
    ],
)
def test_a_latched_fault_names_the_command_lines_remedy(command: str, reset: bool, remedy: str) -> None:
    """Before: the PLC client's "call reset() first" (a Python call) reached the CLI user."""
    exc = PlcError(
        PlcErrorKind.FAULTED, "127.0.0.1:5020", "PLC 127.0.0.1:5020 unit 1 is faulted: ...; call reset() first",
        fault_code=4, fault_joint="yumi_joint_1_l",
    )  # fmt: skip
    message = cli._cli_message(exc, argparse.Namespace(command=command, reset=reset))
    assert remedy in message and "reset()" not in message and "yumi_joint_1_l" in message
