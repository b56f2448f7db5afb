"""One table of bad joint values, shared by the HTTP API test and the CLI test (issue 13 item 2).

Each entry is a raw JSON token, so values that Python's ``json`` module reads but ``json.dumps`` would
never write (``NaN``, ``Infinity``, literals beyond the float range) are sent exactly as a client could
send them. Every boundary that takes joint values must refuse every one of them before the robot moves:
``POST /api/robot/send`` (tests/service/test_strict_values.py) and ``pose2robot send --joints FILE``
(tests/plc/test_send_bad_values.py).

Imported as ``bad_values`` (pytest puts ``tests/`` on ``sys.path``, as for ``browser_peer``).
"""

from __future__ import annotations

import json

from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

#: id -> raw JSON token of one joint value (radians expected).
BAD_JOINT_VALUES: dict[str, str] = {
    "true": "true",  # pydantic's lax mode read it as 1.0 rad and moved the robot there
    "false": "false",
    "numeric string": '"0.5"',  # lax mode: 0.5 rad
    "empty string": '""',
    "null": "null",
    "list": "[0.5]",
    "object": '{"rad": 0.5}',
    "NaN": "NaN",
    "Infinity": "Infinity",
    "-Infinity": "-Infinity",
    "beyond the float range": "1e400",  # json reads inf
    "huge integer": "1" + "0" * 400,  # an int that no float holds
}

#: The joint that carries the bad value (the others are 0.0 rad, a valid target).
BAD_JOINT = URDF_JOINT_NAMES[3]


def joints_document(token: str, joint: str = BAD_JOINT) -> str:
    """``{"joints": {all 14 URDF names: 0.0}}`` as JSON text, with ``joint`` set to the raw ``token``."""
    placeholder = "__BAD_VALUE__"
    doc = {"joints": {n: (placeholder if n == joint else 0.0) for n in URDF_JOINT_NAMES}}
    return json.dumps(doc).replace(f'"{placeholder}"', token)
