"""The human twin corrected to real motion capture stays inside its own range of motion.

A real person cannot leave their range of motion, so a twin corrected to real poses (100 CMU skeletons,
tests/data/mocap_skeletons_cmu.jsonl; data from mocap.cs.cmu.edu, created with funding from NSF
EIA-0196217) should stay within ``RANGE_OF_MOTION`` up to mocap noise.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import HumanJoint
from pose2robot.twins.human.limits import RANGE_OF_MOTION, rom_violations
from pose2robot.twins.human.skeleton import read_skeleton_file

J = HumanJoint
CMU = Path(__file__).resolve().parents[2] / "data" / "mocap_skeletons_cmu.jsonl"
HINGE_CHILDREN = (J.LEFT_WRIST, J.RIGHT_WRIST, J.LEFT_ANKLE, J.RIGHT_ANKLE)


@pytest.fixture(scope="module")
def poses() -> list:
    return [correct_twin(p) for _, p in read_skeleton_file(CMU)]


@pytest.fixture(scope="module")
def violations(poses) -> list[dict[str, list[str]]]:
    return [rom_violations(p.r_local) for p in poses]


def test_most_joints_of_real_poses_are_within_range(violations) -> None:
    """Every joint but the clavicles (see the xfail below) is in range in >= 85 % of real poses."""
    for joint in set(RANGE_OF_MOTION) - {J.LEFT_SHOULDER, J.RIGHT_SHOULDER}:
        inside = np.mean([joint.key not in v for v in violations])
        assert inside >= 0.85, (joint.key, inside)


# Former defect, fixed (the test below guards it): rest geometry vs clavicle ROM: the twin puts the shoulders level
# with the neck (both at 0.818 H) and allows 10° clavicle depression, but skeletons put the neck at the base of the
# neck, ~6 cm above the shoulder joints (CMU median 6.2 cm), so the corrected twin's clavicles are depressed by a
# median 18° and 94-95 % of real CMU poses violate the clavicle range


@pytest.mark.parametrize("joint", [J.LEFT_SHOULDER, J.RIGHT_SHOULDER])
def test_clavicles_of_real_poses_are_within_range(violations, joint: HumanJoint) -> None:
    inside = np.mean([joint.key not in v for v in violations])
    assert inside >= 0.85, inside


# Former defect, fixed (the test below guards it): correction._hinge_frame picks the hinge orientation with the
# smaller twist, not the one that makes the bend a flexion, so a bent real elbow / knee can come out hyperextended:
# on the CMU file the right elbow reads 59° and 63° hyperextension and the right knee 117° (ROM allows 10°; flexion
# 117° would be within the knee's 135°)


def test_real_elbows_and_knees_are_not_hyperextended(poses) -> None:
    worst = []
    for pose in poses:
        for j in HINGE_CHILDREN:
            limit = RANGE_OF_MOTION[j]
            swing, azimuth, _ = limit.swing_twist_deg(pose.r_local[j])
            # hyperextension = swing towards +x for the knee (shank forward), -x for the elbow (forearm back)
            towards_x = np.cos(np.radians(azimuth))
            hyper = towards_x > 0.7 if j in (J.LEFT_ANKLE, J.RIGHT_ANKLE) else towards_x < -0.7
            if hyper:
                worst.append((swing, j.key))
    # a bend is read as hyperextension only within the 10° hyperextension range (correction.py)
    assert max((swing for swing, _ in worst), default=0.0) <= 10.0 + 1e-6, sorted(worst)[-3:]
