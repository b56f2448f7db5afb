"""JSON the API returns beyond ``Transfer.to_json()``: drawing geometry, Euler angles, slider ranges.

``view`` holds what the web page draws without a 3D library: the human twin's 15 joints in its own body
frame (origin pelvis, x forward, y left, z up, m) with the bone list, and each robot arm as a polyline in
the robot's chest-equivalent frame (m): YuMi's 7 joint-frame origins and the flange in ``yumi_body`` (also
under the old key ``arms_yumi_body_m``), InMoov's / NAO's shoulder, elbow and wrist (``RobotMapping.robot_arms``).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from pose2robot.errors import Pose2RobotError
from pose2robot.pipeline import Transfer
from pose2robot.robots import LABELS, get_profile
from pose2robot.robots.base import RobotMapping
from pose2robot.twins.human.joints import JOINT_NAMES, NAME_TO_JOINT, PARENT, HumanJoint
from pose2robot.twins.human.limits import RANGE_OF_MOTION, SwingTwistLimit
from pose2robot.twins.human.manual import EULER_SEQ, ROM_TOL_DEG, euler_deg, set_joints
from pose2robot.twins.human.model import HumanTwin, TwinPose
from pose2robot.twins.yumi.joints import ARM_SIDES, arm_slice
from pose2robot.twins.yumi.model import YumiModel

BONES = [[parent.key, child.key] for child, parent in PARENT.items() if parent is not None]


def _r(v: ArrayLike, nd: int = 5) -> list[float]:
    return [round(float(x), nd) + 0.0 for x in np.asarray(v, dtype=float)]  # + 0.0: no -0.0 in the JSON


def view_json(mapping: RobotMapping) -> dict[str, Any]:
    """Geometry to draw: twin joints (body frame) and robot arm polylines (chest-equivalent frame), metres."""
    p_body = mapping.twin.positions_in_body_frame()
    robot: dict[str, Any] = {"name": mapping.robot, "label": LABELS[mapping.robot]}
    if mapping.robot == "yumi":
        model = YumiModel.default()
        q = np.asarray(mapping.q_rad)
        arms = {side: [_r(T[:3, 3]) for T in model.arm_frames(side, q[arm_slice(side)])] for side in ARM_SIDES}
        robot["arms_yumi_body_m"] = arms
    else:
        arms = {side: [_r(p) for p in mapping.robot_arms[side]] for side in ("left", "right")}
    robot["arms_m"] = arms
    return {
        "human": {"points_body_m": {n: _r(p_body[i]) for i, n in enumerate(JOINT_NAMES)}, "bones": BONES},
        "robot": robot,
    }


def twin_json(twin: TwinPose) -> dict[str, Any]:
    """The twin's JSON (quaternions wxyz, positions) plus each joint's intrinsic XYZ Euler angles (deg,
    :func:`slider_euler_deg`)."""
    out = twin.to_json()
    out["euler_deg"] = {k: _r(v, 4) for k, v in slider_euler_deg(twin).items()}
    out["euler_sequence"] = EULER_SEQ
    return out


def _wrap_deg(a: ArrayLike) -> np.ndarray:
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def slider_euler_deg(twin: TwinPose) -> dict[str, list[float]]:
    """Each joint's rotation as intrinsic XYZ Euler angles that a slider can show.

    Every rotation has two XYZ solutions, ``(x, y, z)`` and ``(x + 180, 180 - y, z + 180)`` (wrapped to
    [-180, 180)); scipy returns the one with |y| <= 90, which shows e.g. a 120° flexion of the upper arm
    (y = -120) as (180, -60, 180). Taken here: the solution with fewer angles outside the joint's slider
    ranges (:func:`slider_ranges_deg`), then the one with the smaller sum of |angles|.
    """
    ranges = slider_ranges_deg()
    out = {}
    for name, e in euler_deg(twin).items():
        a = np.asarray(e)
        b = _wrap_deg([a[0] + 180.0, 180.0 - a[1], a[2] + 180.0])
        lim = np.asarray(ranges.get(name, [[-180.0, 180.0]] * 3))

        def cost(v: np.ndarray, lim: np.ndarray = lim) -> tuple[int, float]:
            outside = int(np.sum((v < lim[:, 0] - 1e-6) | (v > lim[:, 1] + 1e-6)))
            return outside, float(np.sum(np.abs(v)))

        out[name] = [float(v) for v in (a if cost(a) <= cost(b) else b)]
    return out


def transfer_json(transfer: Transfer) -> dict[str, Any]:
    """``Transfer.to_json()`` with Euler angles on the twin, drawing geometry and the report's address."""
    out = transfer.to_json()
    out["human_twin"] = twin_json(transfer.mapping.twin)
    out["view"] = view_json(transfer.mapping)
    out["report_url"] = f"/api/transfers/{transfer.id}/report"
    return out


@cache
def slider_ranges_deg() -> dict[str, list[list[float]]]:
    """Per non-root joint and Euler axis (x, y, z): the interval around 0 (whole degrees, at most ±180)
    that the range of motion allows when that axis alone is turned. Combinations can still be refused."""
    out = {}
    for joint, limit in RANGE_OF_MOTION.items():
        out[HumanJoint(joint).key] = [[_reach(limit, axis, sign) for sign in (-1.0, 1.0)] for axis in range(3)]
    return dict(sorted(out.items(), key=lambda kv: NAME_TO_JOINT[kv[0]]))


def _reach(limit: SwingTwistLimit, axis: int, sign: float) -> float:
    """Largest whole angle (deg, signed) reachable turning Euler ``axis`` alone: 5° steps, then 1°."""

    def ok(angle: float) -> bool:
        e = np.zeros(3)
        e[axis] = sign * angle
        return not limit.violations(Rotation.from_euler(EULER_SEQ, e, degrees=True).as_matrix(), ROM_TOL_DEG)

    angle = 0.0
    for step in (5.0, 1.0):
        while angle + step <= 180.0 and ok(angle + step):
            angle += step
    return sign * angle


#: What the person does when a twin joint's rotation turns, per Euler axis x, y, z. A twin joint's rotation
#: turns the segment that ends at it (the rotation stored at ``left_elbow`` swings the upper arm about the
#: shoulder), so the slider is named by the person's joint that moves: ``left_wrist`` y is "left elbow:
#: bend / straighten". Keys without a side are used for both sides.
SLIDER_MOTIONS: dict[str, tuple[str, tuple[str, str, str]]] = {
    "neck": ("trunk", ("lean sideways", "bend forward / back", "turn")),
    "head": ("head", ("tilt sideways", "nod", "turn")),
    "shoulder": ("shoulder girdle", ("shrug up / down", "roll (arm swings forward / back)", "forward / back")),
    "elbow": ("shoulder", ("arm out to the side / across", "arm forward / back", "upper-arm twist")),
    "wrist": ("elbow", ("bend sideways", "bend / straighten", "forearm twist")),
    "hip": ("pelvis side", ("whole leg out / in", "whole leg forward / back", "whole leg turn")),
    "knee": ("hip", ("leg out to the side / in", "leg forward / back", "thigh twist")),
    "ankle": ("knee", ("bend sideways", "bend / straighten", "lower-leg twist")),
}
#: The pose at which :func:`robot_followers` turns each slider: both arms a little forward and out, elbows
#: bent 60° (at the rest pose a straight arm hides some axes, e.g. the upper-arm twist).
_FOLLOW_REFERENCE = {
    "left_elbow": {"euler_deg": [20.0, -30.0, 0.0]},
    "right_elbow": {"euler_deg": [-20.0, -30.0, 0.0]},
    "left_wrist": {"euler_deg": [0.0, -60.0, 0.0]},
    "right_wrist": {"euler_deg": [0.0, -60.0, 0.0]},
}
_FOLLOW_STEP_DEG = 10.0
_FOLLOW_MIN_DEG = 0.5


def slider_motion(joint: str) -> tuple[str, tuple[str, str, str]]:
    """(the person's joint that moves, e.g. "left elbow"; its motion per Euler axis) of a twin joint."""
    side, _, kind = joint.rpartition("_")
    name, axes = SLIDER_MOTIONS[kind]
    return (f"{side} {name}" if side else name), axes


@cache
def robot_followers(mirror: bool = False, robot: str = "yumi") -> dict[str, list[str]]:
    """Per twin joint with sliders: the joints of ``robot`` that move by more than 0.5° when any of its
    Euler axes turns 10° from a reference pose (``_FOLLOW_REFERENCE``), mapped with ``mirror`` (the twin is
    the person's: mirrored, the person's left arm moves the robot's right). Measured with the mapping
    itself (``profile.map``), so it says what the robot really does: YuMi's arms follow, its trunk, head
    and legs do not; InMoov's waist and head follow too, NAO's head."""
    profile = get_profile(robot)
    reference = set_joints(HumanTwin.default().rest_pose(), _FOLLOW_REFERENCE)
    q0 = profile.map(reference, mirror).q_rad
    angles = slider_euler_deg(reference)
    names = profile.joint_names
    out = {}
    for joint, axes in slider_ranges_deg().items():
        moved = np.zeros(len(names), dtype=bool)
        for axis, (lo, hi) in enumerate(axes):
            e = list(angles[joint])
            e[axis] += _FOLLOW_STEP_DEG if e[axis] + _FOLLOW_STEP_DEG <= hi else -_FOLLOW_STEP_DEG
            if not lo <= e[axis] <= hi:
                continue
            try:
                q = profile.map(set_joints(reference, {joint: {"euler_deg": e}}), mirror).q_rad
            except Pose2RobotError:  # this combination is outside the range of motion: nothing to learn
                continue
            moved |= np.abs(np.degrees(q - q0)) > _FOLLOW_MIN_DEG
        out[joint] = [name for name, m in zip(names, moved, strict=True) if m]
    return out


def slider_labels(mirror: bool = False, robot: str = "yumi") -> dict[str, dict[str, Any]]:
    """Per twin joint with sliders: ``motion`` (the person's joint, e.g. "left elbow"), ``axes`` (what
    each Euler axis x, y, z does) and ``robot_joints`` (the joints of ``robot`` that follow,
    :func:`robot_followers`)."""
    followers = robot_followers(mirror, robot)
    out = {}
    for joint in slider_ranges_deg():
        motion, axes = slider_motion(joint)
        out[joint] = {"motion": motion, "axes": list(axes), "robot_joints": followers[joint]}
    return out
