"""``pose2robot map --robot`` and ``pose2robot robot-sim``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pose2robot.cli.main import main
from pose2robot.robots import get_profile
from pose2robot.robots.link.client import RobotLinkClient

EXAMPLE = str(Path(__file__).resolve().parents[2] / "examples" / "skeleton_wave.json")


@pytest.mark.parametrize("robot", ["inmoov", "nao"])
def test_map_robot_json(robot: str, capsys) -> None:
    assert main(["map", "--skeleton", EXAMPLE, "--robot", robot, "--json", "--mirror"]) == 0
    out = json.loads(capsys.readouterr().out.splitlines()[0])
    profile = get_profile(robot)
    assert out["robot"]["name"] == robot and out["robot"]["order"] == list(profile.joint_names)
    q = np.array([out["robot"]["joints"][n] for n in profile.joint_names])
    assert out["limits_ok"] and not profile.limit_violations(q)
    assert set(out["accuracy"]["type_ii"]) >= {"left", "right", "mean", "direction_error_deg"}


def test_map_yumi_default_unchanged(capsys) -> None:
    assert main(["map", "--skeleton", EXAMPLE, "--json"]) == 0
    default = capsys.readouterr().out
    assert main(["map", "--skeleton", EXAMPLE, "--json", "--robot", "yumi"]) == 0
    assert capsys.readouterr().out == default and "name" not in json.loads(default.splitlines()[0])["robot"]


def test_map_unknown_robot(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["map", "--skeleton", EXAMPLE, "--robot", "asimo"])
    assert "invalid choice: 'asimo'" in capsys.readouterr().err


def test_robot_sim_serves_the_protocol() -> None:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "pose2robot", "robot-sim", "--robot", "nao", "--port", "0"],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        line = proc.stdout.readline()  # "nao robot-PC emulator on 127.0.0.1:PORT (...)"
        port = int(line.split(" on ")[1].split()[0].rsplit(":", 1)[1])
        profile = get_profile("nao")
        with RobotLinkClient(profile, "127.0.0.1", port, timeout_s=2.0) as client:
            client.send_targets(profile.home_rad)
            assert not profile.limit_violations(client.read_joints())
    finally:
        proc.terminate()
        proc.wait(timeout=10)
