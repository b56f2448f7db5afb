"""Paper 000's direct mapping for the YuMi against hand-computed angles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.mapping.arm_error import segment_errors_deg
from pose2robot.mapping.euler import axis_rotation
from pose2robot.mapping.ik import arm_geometry, pointing_axes, rot
from pose2robot.mapping.yumi_euler import Q2_REF_RAD, _calibration, euler_arm, euler_mapping, map_euler
from pose2robot.sequences.temporal import SequenceMapper, TemporalConfig
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD


def _hinge(bend_rad: float) -> np.ndarray:
    """The forearm's rotation in the upper arm for an elbow bent by ``bend`` toward +x (hinge about y)."""
    return axis_rotation(1, -bend_rad)  # rotates -z toward +x


_CASES = [(0.3, 0.0, 0.0, 0.0), (0.0, 0.4, 0.0, 45.0), (0.0, 0.0, -0.7, 90.0), (0.5, -0.3, 1.1, 120.0)]


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize(("q1", "dq2", "q7", "bend_deg"), _CASES)
def test_shoulder_three_to_three_and_elbow_two_to_one(
    side: str, q1: float, dq2: float, q7: float, bend_deg: float
) -> None:
    """A twin rotation built from the robot's own axes at the reference pose comes back angle for angle
    (paper 000 Eq. 3-4), and the elbow bend gives q3 = bend - 90 deg (Eq. 7 with YuMi's elbow zero)."""
    cal = _calibration(side)
    w1, w2, w7 = cal.P[:, 0], cal.P[:, 1], cal.P[:, 2] * cal.sign7
    R_robot = rot(w1, q1) @ rot(w2, dq2) @ rot(w7, q7)
    R_twin = R_robot @ cal.C.T  # the twin's upper-arm rotation that asks for this robot rotation
    q = euler_arm(side, R_twin, _hinge(math.radians(bend_deg)))
    np.testing.assert_allclose(q, [q1, Q2_REF_RAD + dq2, q7, math.radians(bend_deg) - math.pi / 2], atol=1e-9)


@pytest.mark.parametrize("side", ["left", "right"])
def test_rest_pose_points_the_robot_arm_down_and_straight(side: str) -> None:
    q = euler_arm(side, np.eye(3), np.eye(3))
    assert q[3] == pytest.approx(-math.pi / 2)  # straight elbow
    u, f, _, _ = pointing_axes(arm_geometry(side), q)
    np.testing.assert_allclose(u, [0.0, 0.0, -1.0], atol=1e-9)  # the twin's rest: upper arm down
    assert np.degrees(np.arccos(np.clip(u @ f, -1, 1))) < 1.0


def test_skeleton_mapping_is_exact_where_reachable_and_clipped_elsewhere() -> None:
    twin = HumanTwin.default()
    rng = np.random.default_rng(4)
    exact = 0
    for _ in range(40):
        r = np.tile(np.eye(3), (15, 1, 1))
        for j in range(15):
            r[j] = Rotation.from_rotvec(rng.normal(size=3) * 0.5).as_matrix()
        p, _ = twin.forward_kinematics(r)
        q, clipped = map_euler(p)
        assert np.all(q >= LOWER_RAD) and np.all(q <= UPPER_RAD)
        if not clipped:
            assert segment_errors_deg(p, q).max() < 0.5
            exact += 1
    assert exact >= 10  # the test exercises the exact case, not only clipping


def test_euler_mode_plugs_into_the_sequence_mapper() -> None:
    p, _ = HumanTwin.default().forward_kinematics(np.tile(np.eye(3), (15, 1, 1)))
    m = SequenceMapper(euler_mapping(), TemporalConfig(filter=None))
    out = m.step(p, 0.01)
    assert out is not None
    np.testing.assert_allclose(out.q_map_rad, map_euler(p)[0])
