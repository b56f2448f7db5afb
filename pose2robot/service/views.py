"""JSON the API returns beyond ``Transfer.to_json()``: drawing geometry, Euler angles, slider ranges.

``view`` holds what the web page draws without a 3D library: the human twin's 15 joints in its own body
frame (origin pelvis, x forward, y left, z up, m) with the bone list, and each YuMi arm as the polyline of
its 7 joint-frame origins and the flange in ``yumi_body`` (m).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.pipeline import Transfer
from pose2robot.twins.human.joints import JOINT_NAMES, NAME_TO_JOINT, PARENT, HumanJoint
from pose2robot.twins.human.limits import RANGE_OF_MOTION, SwingTwistLimit
from pose2robot.twins.human.manual import EULER_SEQ, ROM_TOL_DEG, euler_deg
from pose2robot.twins.human.model import TwinPose
from pose2robot.twins.yumi.joints import ARM_SIDES, arm_slice
from pose2robot.twins.yumi.model import YumiModel

BONES = [[parent.key, child.key] for child, parent in PARENT.items() if parent is not None]


def _r(v: np.ndarray, nd: int = 5) -> list[float]:
    return [round(float(x), nd) + 0.0 for x in v]  # + 0.0: no -0.0 in the JSON


def view_json(twin: TwinPose, q_rad: np.ndarray) -> dict[str, Any]:
    """Geometry to draw: twin joints (body frame) and robot arm polylines (yumi_body), metres."""
    p_body = twin.positions_in_body_frame()
    model = YumiModel.default()
    arms = {
        side: [_r(T[:3, 3]) for T in model.arm_frames(side, np.asarray(q_rad)[arm_slice(side)])] for side in ARM_SIDES
    }
    return {
        "human": {"points_body_m": {n: _r(p_body[i]) for i, n in enumerate(JOINT_NAMES)}, "bones": BONES},
        "robot": {"arms_yumi_body_m": arms},
    }


def twin_json(twin: TwinPose) -> dict[str, Any]:
    """The twin's JSON (quaternions wxyz, positions) plus each joint's intrinsic XYZ Euler angles (deg,
    :func:`slider_euler_deg`)."""
    out = twin.to_json()
    out["euler_deg"] = {k: _r(v, 4) for k, v in slider_euler_deg(twin).items()}
    out["euler_sequence"] = EULER_SEQ
    return out


def _wrap_deg(a: np.ndarray) -> np.ndarray:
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
    out["view"] = view_json(transfer.mapping.twin, transfer.mapping.q_rad)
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
