"""Strict numbers at the HTTP boundary (issue 13 item 2): ``POST /api/robot/send`` accepted ``true`` and
``"0.5"`` as joint values (pydantic's lax mode) and moved the robot to 1.0 and 0.5 rad. The table of bad
values is shared with the CLI test (tests/bad_values.py); the twin's Euler angles and quaternions and the
skeleton JSON of /api/map are checked with the same values."""

from __future__ import annotations

import pytest
from bad_values import BAD_JOINT, BAD_JOINT_VALUES, joints_document

from .helpers import AUTH, assert_error

JSON = {"Content-Type": "application/json"}
BAD = pytest.mark.parametrize("token", list(BAD_JOINT_VALUES.values()), ids=list(BAD_JOINT_VALUES))


@BAD
def test_robot_send_refuses_a_bad_joint_value_and_the_robot_stays(robot_client, sim, token):
    r = robot_client.post("/api/robot/send", content=joints_document(token), headers={**AUTH, **JSON})
    message = assert_error(r, 422, "ValidationError", BAD_JOINT)
    assert "number" in message
    assert sim.writes == 0  # nothing reached the PLC


def test_robot_send_takes_integers_and_floats(robot_client, sim):
    """The strict type still takes what JSON calls a number: 0 and 0.0 (the robot moves to zero)."""
    r = robot_client.post("/api/robot/send", content=joints_document("0"), headers={**AUTH, **JSON})
    assert r.status_code == 200, r.text
    assert sim.writes > 0


@BAD
def test_twin_euler_angles_and_quaternions_refuse_a_bad_value(client, token):
    before = client.get("/api/twin").json()["twin"]["euler_deg"]
    for rotation in (f'{{"euler_deg": [0, {token}, 0]}}', f'{{"quaternion": [1, 0, {token}, 0]}}'):
        body = f'{{"joints": {{"left_elbow": {rotation}}}}}'
        assert_error(client.put("/api/twin", content=body, headers=JSON), 422, "ValidationError", "left_elbow")
    assert client.get("/api/twin").json()["twin"]["euler_deg"] == before  # nothing changed


@BAD
def test_map_refuses_a_bad_coordinate(client, token):
    from pose2robot.twins.human.joints import JOINT_NAMES

    joints = ", ".join(f'"{n}": [0, 0, {token if n == "neck" else 1.0}]' for n in JOINT_NAMES)
    r = client.post("/api/map", content=f'{{"joints": {{{joints}}}, "units": "m"}}', headers=JSON)
    assert_error(r, 400, "InvalidSkeleton", "neck")
