"""Semi-automatic mode: set the human twin's joint rotations by hand (paper 001, §3.1 and Fig. 9).

A person sets some or all joints of a twin pose — as Euler angles in degrees (intrinsic ``XYZ`` about the
segment's own axes: x forward, y left, z along the rest up axis; see docs/conventions.md) or as unit
quaternions ``[w, x, y, z]`` — starting from the last recognised pose or from the neutral (rest) pose.
Every set rotation is validated against the twin's range of motion (``limits.py``); nothing is clipped: a
value outside it is refused with a message naming the joint and the limit.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput, JointLimitError, LimitViolation
from pose2robot.twins.human.joints import JOINT_NAMES, NAME_TO_JOINT, HumanJoint
from pose2robot.twins.human.limits import RANGE_OF_MOTION
from pose2robot.twins.human.model import TwinPose

EULER_SEQ = "XYZ"
#: Tolerance on range-of-motion checks of hand-set rotations (degrees).
ROM_TOL_DEG = 1e-6


def rotation_from_spec(name: str, spec: Any) -> np.ndarray:
    """3x3 rotation from ``{"euler_deg": [x, y, z]}`` or ``{"quaternion": [w, x, y, z]}``."""
    if not isinstance(spec, Mapping) or len(set(spec) & {"euler_deg", "quaternion"}) != 1 or len(spec) != 1:
        raise InvalidInput(
            f'joint {name}: give exactly one of {{"euler_deg": [x, y, z]}} (degrees, intrinsic '
            f'{EULER_SEQ}) or {{"quaternion": [w, x, y, z]}}, got {spec!r}'
        )
    key, value = next(iter(spec.items()))
    size = 3 if key == "euler_deg" else 4
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.full(0, np.nan)
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise InvalidInput(f"joint {name}: {key} must be {size} finite numbers, got {value!r}")
    if key == "euler_deg":
        R: np.ndarray = Rotation.from_euler(EULER_SEQ, v, degrees=True).as_matrix()
        return R
    n = np.linalg.norm(v)
    if abs(n - 1.0) > 1e-3:
        raise InvalidInput(
            f"joint {name}: quaternion {value!r} must be a unit quaternion [w, x, y, z] (its norm is {n:.4f})"
        )
    R = Rotation.from_quat(np.r_[v[1:], v[0]] / n).as_matrix()
    return R


def euler_deg(pose: TwinPose) -> dict[str, list[float]]:
    """Each joint's local rotation as intrinsic XYZ Euler angles in degrees (what the sliders show)."""
    with warnings.catch_warnings():  # gimbal lock: scipy sets the third angle to 0, which is still exact
        warnings.simplefilter("ignore", UserWarning)
        e = Rotation.from_matrix(pose.r_local).as_euler(EULER_SEQ, degrees=True)
    return {name: [float(v) for v in e[i]] for i, name in enumerate(JOINT_NAMES)}


def set_joints(pose: TwinPose, joints: Mapping[str, Any]) -> TwinPose:
    """A new pose with the given joints set (``{name: {"euler_deg": [...]}}`` or ``{"quaternion": [...]}``).

    Raises InvalidInput for unknown names or malformed values and JointLimitError (listing every problem)
    for rotations outside the range of motion. The pelvis (root orientation) has no limit.
    """
    if not isinstance(joints, Mapping) or not joints:
        raise InvalidInput(f"joints must be a non-empty object {{name: rotation}}; names: {', '.join(JOINT_NAMES)}")
    unknown = sorted(set(joints) - set(JOINT_NAMES))
    if unknown:
        raise InvalidInput(f"unknown joint(s) {', '.join(map(str, unknown))}; valid names: {', '.join(JOINT_NAMES)}")
    r_local = pose.r_local.copy()
    problems: list[LimitViolation] = []
    for name, spec in joints.items():
        j = NAME_TO_JOINT[name]
        r = rotation_from_spec(name, spec)
        if j != HumanJoint.PELVIS:
            found = RANGE_OF_MOTION[j].limit_violations(r, ROM_TOL_DEG, name)
            problems += [replace(v, text=f"{name}: {v.text}") for v in found]
        r_local[j] = r
    if problems:
        raise JointLimitError.of(problems, "outside the human twin's range of motion")
    return replace(pose, r_local=r_local)
