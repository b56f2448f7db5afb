"""Robot profiles: paper-000 mapping against hand-computed angles, NAO by hand, YuMi unchanged, mirror,
limits under random poses (property tests)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.mapping.retarget import MappingConfig, map_skeleton
from pose2robot.robots import ROBOTS, get_profile
from pose2robot.robots.base import mirror_twin
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.model import HumanTwin, TwinPose
from pose2robot.twins.human.skeleton import mirror_skeleton, read_skeleton_file

EXAMPLE = str(Path(__file__).resolve().parents[2] / "examples" / "skeleton_wave.json")


def _deg(profile, q) -> dict[str, float]:
    return {n: math.degrees(v) for n, v in zip(profile.joint_names, q, strict=True)}


def _rot(axis: str, deg: float) -> np.ndarray:
    return Rotation.from_euler(axis, deg, degrees=True).as_matrix()


def _pose(**local: np.ndarray) -> TwinPose:
    twin = HumanTwin.default()
    r = np.broadcast_to(np.eye(3), (15, 3, 3)).copy()
    for name, R in local.items():
        r[J[name.upper()]] = R
    return TwinPose(twin, r, np.zeros(3))


def test_inmoov_paper000_hand_computed() -> None:
    p = get_profile("inmoov")
    # left upper arm in the chest: Rx(30°) Ry(-40°) Rz(20°) -> shoulder_out 30, lift -40, roll 20 (Eq. 4);
    # forearm bent 50° about the twin's hinge (-y): Ω = 130° -> elbow_flex = Ω - 180 = -50 (Eq. 7);
    # head Rz(20°) Ry(10°) -> pan 20, tilt 10, roll 0 (Eq. 8); spine Rz(30°) Rx(10°) -> waist pan 30, roll 10
    pose = _pose(
        left_elbow=_rot("x", 30) @ _rot("y", -40) @ _rot("z", 20),
        left_wrist=Rotation.from_rotvec([0, -math.radians(50), 0]).as_matrix(),
        right_elbow=_rot("x", -25) @ _rot("y", -70) @ _rot("z", -10),
        right_wrist=Rotation.from_rotvec([0, -math.radians(80), 0]).as_matrix(),
        head=_rot("z", 20) @ _rot("y", 10),
        neck=_rot("z", 30) @ _rot("x", 10),
    )
    r = p.map_twin(pose)
    q = _deg(p, r.q_rad)
    expected = {
        "l_shoulder_out_joint": 30,
        "l_shoulder_lift_joint": -40,
        "l_upper_arm_roll_joint": 20,
        "l_elbow_flex_joint": -50,
        "r_shoulder_out_joint": -25,
        "r_shoulder_lift_joint": -70,
        "r_upper_arm_roll_joint": -10,
        "r_elbow_flex_joint": -80,
        "head_pan_joint": 20,
        "head_tilt_joint": 10,
        "head_roll_joint": 0,
        "waist_pan_joint": 30,
        "waist_roll_joint": 10,
        "l_wrist_roll_joint": 0,
    }
    for name, v in expected.items():
        assert q[name] == pytest.approx(v, abs=1e-9), name
    assert r.reachable and r.saturated == ()
    np.testing.assert_allclose(r.direction_errors_deg(), 0.0, atol=1e-5)  # 3 -> 3 and the hinge: exact


def test_inmoov_limits_hold_the_arm_and_say_so() -> None:
    p = get_profile("inmoov")
    r = p.map_twin(HumanTwin.default().rest_pose())  # arms straight down: below shoulder_out 5°, elbow 15°
    q = _deg(p, r.q_rad)
    assert q["l_shoulder_out_joint"] == pytest.approx(5) and q["r_shoulder_out_joint"] == pytest.approx(-5)
    assert {"l_shoulder_out_joint", "r_shoulder_out_joint"} <= set(r.saturated) and not r.reachable
    assert r.direction_errors_deg()[[0, 2]] == pytest.approx([5.0, 5.0], abs=1e-6)


def _skeleton_with_left_arm(upper: np.ndarray, fore: np.ndarray) -> np.ndarray:
    twin = HumanTwin.default()
    p = twin.rest_positions_m.copy()
    lu, lf = twin.segment_lengths_m[J.LEFT_ELBOW], twin.segment_lengths_m[J.LEFT_WRIST]
    p[J.LEFT_ELBOW] = p[J.LEFT_SHOULDER] + lu * upper / np.linalg.norm(upper)
    p[J.LEFT_WRIST] = p[J.LEFT_ELBOW] + lf * fore / np.linalg.norm(fore)
    return p


def test_nao_hand_computed() -> None:
    p = get_profile("nao")
    # upper arm straight forward (pitch 0, roll 0), forearm raised 60° above it: ElbowRoll -60, ElbowYaw -90
    skel = _skeleton_with_left_arm(
        np.array([1.0, 0, 0]), np.array([math.cos(math.radians(60)), 0, math.sin(math.radians(60))])
    )
    r = p.map_skeleton(skel)
    q = _deg(p, r.q_rad)
    assert q["LShoulderPitch"] == pytest.approx(0, abs=1e-6) and q["LShoulderRoll"] == pytest.approx(0, abs=1e-6)
    assert q["LElbowRoll"] == pytest.approx(-60, abs=1e-6) and q["LElbowYaw"] == pytest.approx(-90, abs=1e-6)
    assert q["RShoulderPitch"] == pytest.approx(90, abs=1e-6)  # right arm hangs: pitch +90°
    assert r.direction_errors_deg()[:2] == pytest.approx([0, 0], abs=1e-5)
    # arm lifted 45° sideways and forward-down: pitch = atan2(-u_z, u_x), roll = asin(u_y)
    u = np.array([0.5, math.sqrt(0.5), -0.5])
    r = p.map_skeleton(_skeleton_with_left_arm(u, u + np.array([0.3, 0, 0.2])))
    q = _deg(p, r.q_rad)
    assert q["LShoulderRoll"] == pytest.approx(45, abs=1e-6) and q["LShoulderPitch"] == pytest.approx(45, abs=1e-6)


def test_nao_straight_arm_takes_the_hinge() -> None:
    p = get_profile("nao")
    straight = p.map_skeleton(_skeleton_with_left_arm(np.array([1.0, 0, 0]), np.array([1.0, 0, 0])))
    bent = p.map_skeleton(_skeleton_with_left_arm(np.array([1.0, 0, 0]), np.array([1.0, 0, 0.05])))
    i = p.joint_names.index("LElbowYaw")
    assert "LElbowRoll" in straight.saturated  # 2° minimum bend
    assert math.degrees(straight.q_rad[i]) == pytest.approx(math.degrees(bent.q_rad[i]), abs=3.0)


def test_yumi_profile_is_the_existing_mapping() -> None:
    (where, skel), *_ = read_skeleton_file(EXAMPLE)
    p = get_profile("yumi")
    for mirror in (False, True):
        ours = p.map_skeleton(skel, mirror=mirror)
        ref = map_skeleton(skel, MappingConfig(mirror=mirror))
        assert np.array_equal(ours.q_rad, ref.q_rad) and ours.to_json() == ref.to_json()
        assert ours.accuracy == ref.accuracy and ours.saturated == ref.saturated


def test_mirror_twin_equals_mirrored_skeleton() -> None:
    (_, skel), *_ = read_skeleton_file(EXAMPLE)
    a = mirror_twin(correct_twin(skel))
    b = correct_twin(mirror_skeleton(skel))
    np.testing.assert_allclose(a.p_m, b.p_m, atol=1e-9)
    np.testing.assert_allclose(a.g[1:], b.g[1:], atol=1e-9)
    for robot in ("inmoov", "nao"):
        prof = get_profile(robot)
        np.testing.assert_allclose(
            prof.map(correct_twin(skel), mirror=True).q_rad, prof.map_skeleton(skel, mirror=True).q_rad, atol=1e-7
        )


def test_unknown_robot() -> None:
    with pytest.raises(InvalidInput, match=r"robot must be one of \['yumi', 'inmoov', 'nao'\]"):
        get_profile("asimo")


_angles = st.lists(st.floats(-math.pi, math.pi), min_size=45, max_size=45)


@settings(max_examples=60, deadline=None)
@given(rotvecs=_angles, mirror=st.booleans())
def test_random_twin_poses_stay_inside_limits(rotvecs: list[float], mirror: bool) -> None:
    r = Rotation.from_rotvec(np.array(rotvecs).reshape(15, 3)).as_matrix()
    pose = TwinPose(HumanTwin.default(), r, np.zeros(3))
    for robot in ("inmoov", "nao"):
        prof = get_profile(robot)
        out = prof.map(pose, mirror=mirror)
        assert np.isfinite(out.q_rad).all()
        assert not prof.limit_violations(out.q_rad)
        assert np.isfinite(out.accuracy.mean_pct)


def test_every_robot_maps_the_example_within_limits() -> None:
    for where, skel in read_skeleton_file(EXAMPLE):
        for robot in ROBOTS:
            prof = get_profile(robot)
            out = prof.map_skeleton(skel)
            assert not prof.limit_violations(out.q_rad), (robot, where)
