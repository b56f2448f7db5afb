"""``pose2robot send --joints FILE`` refuses every bad joint value of the table shared with the HTTP API
test (tests/bad_values.py, issue 13 item 2): exit 2, a message naming the joint, nothing written."""

from __future__ import annotations

import pytest
from bad_values import BAD_JOINT, BAD_JOINT_VALUES, joints_document

from pose2robot.cli.main import main

CASES = [pytest.param(token, id=name) for name, token in BAD_JOINT_VALUES.items()]


@pytest.mark.parametrize("token", CASES)
def test_send_refuses_a_bad_joint_value(tmp_path, sim, capsys, token):
    path = tmp_path / "joints.json"
    path.write_text(joints_document(token))
    assert main(["send", "--joints", str(path), "--plc", f"127.0.0.1:{sim.port}"]) == 2
    err = capsys.readouterr().err
    assert BAD_JOINT in err and "Traceback" not in err
    assert sim.writes == 0
