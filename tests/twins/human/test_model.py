"""Human twin: 15-joint tree, anthropometric segment lengths scaled by stature, FK, quaternions, JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.twins.human.anthropometry import NECK_ABOVE_SHOULDERS, Anthropometry
from pose2robot.twins.human.joints import (
    ARM_JOINTS,
    JOINT_NAMES,
    MIRROR_OF,
    PARENT,
    PARENT_INDEX,
    SEGMENT_OF,
    HumanJoint,
)
from pose2robot.twins.human.model import HumanTwin, TwinPose

J = HumanJoint
STATURES = (0.9, 1.5, 1.75, 2.05)

#: Drillis & Contini (1966) via Winter (2009), Fig. 4.1: fractions of stature H (the cited source).
WINTER = {
    "shoulder": 0.818,
    "hip": 0.530,
    "knee": 0.285,
    "ankle": 0.039,
    "shoulder_width": 0.259,
    "hip_width": 0.191,
    "upper_arm": 0.186,
    "forearm": 0.146,
}
#: Anatomical parent of every joint, written out from the issue (pelvis root).
EXPECTED_PARENT = {
    "neck": "pelvis",
    "head": "neck",
    "left_shoulder": "neck",
    "right_shoulder": "neck",
    "left_elbow": "left_shoulder",
    "right_elbow": "right_shoulder",
    "left_wrist": "left_elbow",
    "right_wrist": "right_elbow",
    "left_hip": "pelvis",
    "right_hip": "pelvis",
    "left_knee": "left_hip",
    "right_knee": "right_hip",
    "left_ankle": "left_knee",
    "right_ankle": "right_knee",
}


def _random_local_rotations(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    return Rotation.from_rotvec(rng.normal(size=(15, 3)) * scale).as_matrix()


# ---- the tree ---------------------------------------------------------------------------------------


def test_fifteen_named_joints() -> None:
    parts = ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
    sides = [f"{s}_{p}" for s in ("left", "right") for p in parts]
    assert sorted(JOINT_NAMES) == sorted(["head", "neck", "pelvis", *sides])
    assert len(set(JOINT_NAMES)) == 15 == len(HumanJoint)


def test_kinematic_tree_is_anatomical_and_rooted_at_pelvis() -> None:
    assert PARENT[J.PELVIS] is None
    assert {j.key: p.key for j, p in PARENT.items() if p is not None} == EXPECTED_PARENT
    for j, parent in enumerate(PARENT_INDEX):
        assert parent < j  # parents come first: FK can run in index order
    assert set(SEGMENT_OF) == set(HumanJoint) - {J.PELVIS}
    assert ARM_JOINTS == {
        "left": (J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST),
        "right": (J.RIGHT_SHOULDER, J.RIGHT_ELBOW, J.RIGHT_WRIST),
    }


def test_mirror_of_swaps_sides_and_is_an_involution() -> None:
    for j in HumanJoint:
        m = MIRROR_OF[j]
        assert MIRROR_OF[m] == j
        expected = j.key.replace("left", "@").replace("right", "left").replace("@", "right")
        assert m.key == expected


# ---- anthropometry ----------------------------------------------------------------------------------


@pytest.mark.parametrize("stature", STATURES)
def test_segment_lengths_are_the_cited_ratios_times_stature(stature: float) -> None:
    twin = HumanTwin(Anthropometry(stature))
    L = dict(zip(JOINT_NAMES, twin.segment_lengths_m, strict=True))
    p = dict(zip(JOINT_NAMES, twin.rest_positions_m, strict=True))
    h = stature
    for side in ("left", "right"):
        assert L[f"{side}_elbow"] == pytest.approx(WINTER["upper_arm"] * h, abs=1e-12)
        assert L[f"{side}_wrist"] == pytest.approx(WINTER["forearm"] * h, abs=1e-12)
        assert L[f"{side}_knee"] == pytest.approx((WINTER["hip"] - WINTER["knee"]) * h, abs=1e-12)
        assert L[f"{side}_ankle"] == pytest.approx((WINTER["knee"] - WINTER["ankle"]) * h, abs=1e-12)
    shoulder_width = np.linalg.norm(p["left_shoulder"] - p["right_shoulder"])
    assert shoulder_width == pytest.approx(WINTER["shoulder_width"] * h)
    assert np.linalg.norm(p["left_hip"] - p["right_hip"]) == pytest.approx(WINTER["hip_width"] * h)
    # the neck joint sits NECK_ABOVE_SHOULDERS (a documented engineering choice, not a Winter figure)
    # above the shoulder line
    neck_height = WINTER["shoulder"] + NECK_ABOVE_SHOULDERS
    assert L["neck"] == pytest.approx((neck_height - WINTER["hip"]) * h)
    assert L["head"] == pytest.approx((1.0 - neck_height) * h)
    assert p["neck"][2] - p["left_shoulder"][2] == pytest.approx(NECK_ABOVE_SHOULDERS * h)
    # heights above the floor (the floor is ankle height below the ankles)
    floor = p["left_ankle"][2] - WINTER["ankle"] * h
    assert p["head"][2] - floor == pytest.approx(h)
    assert p["left_shoulder"][2] - floor == pytest.approx(WINTER["shoulder"] * h)
    assert p["pelvis"][2] - floor == pytest.approx(WINTER["hip"] * h)
    assert p["right_knee"][2] - floor == pytest.approx(WINTER["knee"] * h)


def test_rest_pose_frame_and_symmetry() -> None:
    """Body frame: x forward, y to the person's left, z up; the rest pose is left/right symmetric."""
    p = HumanTwin.default().rest_positions_m
    assert np.allclose(p[J.PELVIS], 0.0)
    assert p[J.LEFT_SHOULDER][1] > 0 > p[J.RIGHT_SHOULDER][1]
    assert p[J.LEFT_HIP][1] > 0 > p[J.RIGHT_HIP][1]
    assert p[J.HEAD][2] > p[J.NECK][2] > 0 > p[J.LEFT_KNEE][2]
    mirrored = (p * [1.0, -1.0, 1.0])[[int(MIRROR_OF[j]) for j in HumanJoint]]
    assert np.allclose(mirrored, p, atol=1e-15)
    assert np.allclose(p[:, 0], 0.0)  # standing straight, arms hanging: everything in the frontal plane


def test_rest_positions_scale_linearly_with_stature() -> None:
    base = HumanTwin(Anthropometry(1.0)).rest_positions_m
    for h in STATURES:
        assert np.allclose(HumanTwin(Anthropometry(h)).rest_positions_m, h * base, atol=1e-14)


@pytest.mark.parametrize("stature", [0.0, -1.7, 0.49, 2.51, 170.0, float("nan")])
def test_implausible_stature_is_refused(stature: float) -> None:
    with pytest.raises(InvalidInput, match="stature"):
        Anthropometry(stature)


# ---- forward kinematics -------------------------------------------------------------------------------


def test_fk_of_identity_is_the_rest_pose() -> None:
    twin = HumanTwin.default()
    p, g = twin.forward_kinematics(np.broadcast_to(np.eye(3), (15, 3, 3)).copy())
    assert np.allclose(p, twin.rest_positions_m, atol=1e-15)
    assert np.allclose(g, np.eye(3))
    assert np.allclose(twin.rest_pose().p_m, twin.rest_positions_m)


@pytest.mark.parametrize("seed", range(5))
def test_fk_keeps_segment_lengths_and_composes_frames(seed: int) -> None:
    rng = np.random.default_rng(seed)
    twin = HumanTwin(Anthropometry(rng.uniform(1.2, 2.0)))
    r = _random_local_rotations(rng, 1.5)
    root = rng.normal(size=3)
    p, g = twin.forward_kinematics(r, root)
    assert np.allclose(p[J.PELVIS], root)
    for j in range(1, 15):
        parent = PARENT_INDEX[j]
        assert np.allclose(g[j], g[parent] @ r[j], atol=1e-14)
        assert np.linalg.norm(p[j] - p[parent]) == pytest.approx(twin.segment_lengths_m[j], abs=1e-12)
        rest_offset = twin.rest_positions_m[j] - twin.rest_positions_m[parent]
        assert np.allclose(p[j] - p[parent], g[j] @ rest_offset)


@pytest.mark.parametrize("seed", range(3))
def test_fk_rotating_the_root_rotates_the_whole_body(seed: int) -> None:
    rng = np.random.default_rng(seed)
    twin = HumanTwin.default()
    r = _random_local_rotations(rng)
    extra = Rotation.random(random_state=rng).as_matrix()
    p, _ = twin.forward_kinematics(r)
    r2 = r.copy()
    r2[0] = extra @ r[0]
    p2, _ = twin.forward_kinematics(r2)
    assert np.allclose(p2, p @ extra.T, atol=1e-12)


def test_positions_in_body_frame_undo_the_root_pose() -> None:
    rng = np.random.default_rng(7)
    twin = HumanTwin.default()
    r = _random_local_rotations(rng)
    r[0] = np.eye(3)
    local = TwinPose(twin, r, np.zeros(3)).p_m
    r_moved = r.copy()
    r_moved[0] = Rotation.random(random_state=rng).as_matrix()
    moved = TwinPose(twin, r_moved, np.array([3.0, -1.0, 0.5]))
    assert np.allclose(moved.positions_in_body_frame(), local, atol=1e-12)


# ---- quaternions and JSON -----------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_one_unit_quaternion_per_joint_wxyz(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r = _random_local_rotations(rng, 2.0)
    pose = TwinPose(HumanTwin.default(), r, np.zeros(3))
    q = pose.quaternions_wxyz()
    assert q.shape == (15, 4)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.all(q[:, 0] >= 0)
    back = Rotation.from_quat(np.concatenate([q[:, 1:], q[:, :1]], axis=1)).as_matrix()  # scipy is xyzw
    assert np.allclose(back, r, atol=1e-12)


def test_twin_pose_json_round_trip() -> None:
    rng = np.random.default_rng(11)
    pose = TwinPose(HumanTwin.default(), _random_local_rotations(rng), rng.normal(size=3))
    obj = json.loads(json.dumps(pose.to_json(), allow_nan=False))
    assert list(obj["joints"]) == list(JOINT_NAMES)
    assert obj["quaternion_order"] == "wxyz" and obj["units"] == "m"
    q = np.array([obj["joints"][n] for n in JOINT_NAMES])
    assert np.allclose(q, pose.quaternions_wxyz())
    positions = np.array([obj["positions"][n] for n in JOINT_NAMES])
    assert np.allclose(positions, pose.p_m)
    # the quaternions alone rebuild the pose
    r = Rotation.from_quat(np.concatenate([q[:, 1:], q[:, :1]], axis=1)).as_matrix()
    assert np.allclose(TwinPose(HumanTwin.default(), r, positions[0]).p_m, positions, atol=1e-12)
