"""The 14 YuMi arm joints: names, index maps and ABB's limits.

``YumiJoint`` is the project's canonical order: the left arm in chain order (ABB axes 1, 2, 7, 3, 4, 5, 6),
then the right arm. It equals the URDF chain order of each arm and the PLC register order (docs/plc.md).
URDF angles equal ABB axis angles: no sign flips, no zero offsets.

Limits are ABB's IRB 14000 product specification (see docs/conventions.md and models/yumi/README.md):
axes 1, 2, 7, 3 = ±168.5°, −143.5..+43.5°, ±168.5°, −123.5..+80° at 180°/s; axes 4, 5, 6 = ±290°,
−88..+138°, ±229° at 400°/s. Both arms share the same ranges.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from pose2robot.errors import LimitViolation
from pose2robot.twins import axis_limits
from pose2robot.twins.axis_limits import check_axis_limits, describe_violations
from pose2robot.twins.human.joints import SIDES


class YumiJoint(IntEnum):
    J1_L = 0
    J2_L = 1
    J7_L = 2
    J3_L = 3
    J4_L = 4
    J5_L = 5
    J6_L = 6
    J1_R = 7
    J2_R = 8
    J7_R = 9
    J3_R = 10
    J4_R = 11
    J5_R = 12
    J6_R = 13

    @property
    def urdf_name(self) -> str:
        axis, side = self.name[1:].split("_")
        return f"yumi_joint_{axis}_{side.lower()}"

    @property
    def abb_axis(self) -> int:
        return int(self.name[1:].split("_")[0])

    @property
    def side(self) -> str:
        return "left" if self.name.endswith("_L") else "right"


#: The robot's own left and right arm: the sides of a body, named as the person's (``twins.human.joints``).
ARM_SIDES = SIDES
#: ABB axis number of each of the 7 chain positions of one arm.
CHAIN_ABB_AXES = (1, 2, 7, 3, 4, 5, 6)
#: URDF joint names in canonical (= PLC register) order.
URDF_JOINT_NAMES: tuple[str, ...] = tuple(j.urdf_name for j in YumiJoint)
URDF_NAME_TO_JOINT = {j.urdf_name: j for j in YumiJoint}

_ABB_RANGE_DEG = {
    1: (-168.5, 168.5),
    2: (-143.5, 43.5),
    7: (-168.5, 168.5),
    3: (-123.5, 80.0),
    4: (-290.0, 290.0),
    5: (-88.0, 138.0),
    6: (-229.0, 229.0),
}
_ABB_SPEED_DEG_S = {1: 180.0, 2: 180.0, 7: 180.0, 3: 180.0, 4: 400.0, 5: 400.0, 6: 400.0}

#: (14,) lower / upper position limits in radians, canonical order.
LOWER_RAD = np.deg2rad([_ABB_RANGE_DEG[j.abb_axis][0] for j in YumiJoint])
UPPER_RAD = np.deg2rad([_ABB_RANGE_DEG[j.abb_axis][1] for j in YumiJoint])
#: (14,) maximum axis speeds in rad/s, canonical order.
MAX_SPEED_RAD_S = np.deg2rad([_ABB_SPEED_DEG_S[j.abb_axis] for j in YumiJoint])
for _a in (LOWER_RAD, UPPER_RAD, MAX_SPEED_RAD_S):
    _a.setflags(write=False)


def arm_slice(side: str) -> slice:
    """Slice of the canonical 14-vector that holds one arm (``"left"`` or ``"right"``)."""
    if side not in ARM_SIDES:
        raise ValueError(f"side must be one of {ARM_SIDES}, got {side!r}")
    return slice(0, 7) if side == "left" else slice(7, 14)


def limit_violations(q_rad: np.ndarray, tol_rad: float = 0.0) -> list[str]:
    """Describe every joint of a (14,) vector that is non-finite or outside ABB's range (empty if none)."""
    return describe_violations(URDF_JOINT_NAMES, q_rad, LOWER_RAD, UPPER_RAD, tol_rad)


def range_violations(q_rad: np.ndarray, tol_rad: float = 0.0) -> list[LimitViolation]:
    """Every finite joint of a (14,) vector outside ABB's range, as fields (non-finite values are skipped)."""
    return axis_limits.range_violations(URDF_JOINT_NAMES, q_rad, LOWER_RAD, UPPER_RAD, tol_rad)


def check_joint_limits(q_rad: np.ndarray, tol_rad: float, context: str) -> None:
    """Raise for a (14,) vector a robot must not receive: InvalidInput if a value is non-finite or the
    shape is wrong, JointLimitError (fields of the first joint, every violation listed) if outside ABB's
    range. ``context`` starts the message, e.g. "refusing to send joint targets"."""
    check_axis_limits(URDF_JOINT_NAMES, q_rad, LOWER_RAD, UPPER_RAD, tol_rad, context)
