"""How well a YuMi joint vector points the robot's arms like a person's: the figures that compare mappings.

For a skeleton (15, 3) and joints q (14,): the person's upper-arm and forearm directions in the twin's chest
frame (the human twin corrected to the skeleton, ``mapping.retarget.chest_arms``; the chest frame is
``yumi_body``) against the robot's upper-arm axis (joint 7) and forearm axis (joint 4) of each arm
(``mapping.ik.pointing_axes``). The error of a segment is the angle between the two directions (deg); a
frame's arm direction error is the largest of the four segments.
"""

from __future__ import annotations

import numpy as np

from pose2robot.mapping.ik import arm_geometry, pointing_axes
from pose2robot.mapping.retarget import chest_arms
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import SIDES
from pose2robot.twins.human.skeleton import mirror_skeleton
from pose2robot.twins.yumi.joints import arm_slice


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), float(a @ b))))


def segment_errors_deg(p_m: np.ndarray, q_rad: np.ndarray, mirror: bool = False) -> np.ndarray:
    """(4,) deg: left upper arm, left forearm, right upper arm, right forearm."""
    p = np.asarray(p_m, dtype=float)
    human = chest_arms(correct_twin(mirror_skeleton(p) if mirror else p))
    out = []
    for side in SIDES:
        arm = human[side]
        u, f, _, _ = pointing_axes(arm_geometry(side), np.asarray(q_rad, dtype=float)[arm_slice(side)][:4])
        out += [_angle_deg(u, arm[1] - arm[0]), _angle_deg(f, arm[2] - arm[1])]
    return np.array(out)
