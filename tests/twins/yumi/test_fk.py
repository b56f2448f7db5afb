"""YumiModel forward kinematics against the reference samples, and FK properties.

Reference figures: tests/data/yumi_fk_samples.json (copied from the reference folder by
``scripts/build_yumi_model.py --test-data``): 20 configurations with every joint position/axis and the
link_7 / gripper_base poses, computed from the Örebro URDF and cross-checked with two URDF libraries.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.resources import asset_path
from pose2robot.twins.yumi.joints import ARM_SIDES, LOWER_RAD, UPPER_RAD, URDF_JOINT_NAMES, arm_slice
from pose2robot.twins.yumi.model import FLANGE_LINK, YumiModel

log = logging.getLogger(__name__)
DATA = Path(__file__).resolve().parents[2] / "data"
SAMPLES = json.loads((DATA / "yumi_fk_samples.json").read_text())["samples"]
POS_TOL_M = 1e-3
ROT_TOL_DEG = 0.1
MIRROR_X_Z = np.diag([1.0, -1.0, 1.0])
#: Sign of each chain position (ABB axes 1, 2, 7, 3, 4, 5, 6) when a left pose is mirrored to the right arm.
MIRROR_SIGN = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


@pytest.fixture(scope="module")
def model() -> YumiModel:
    return YumiModel.default()


def _q14(sample: dict) -> np.ndarray:
    return np.array([sample["q"][n] for n in URDF_JOINT_NAMES])


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(Rotation.from_matrix(Ra.T @ Rb).magnitude()))


def _unit_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors (atan2 form: accurate near 0 deg, unlike arccos of the dot product)."""
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b))))


def test_reference_samples_every_frame(model: YumiModel) -> None:
    """Every joint frame and the flange, at every sample: <= 1 mm and <= 0.1 deg (max errors logged)."""
    worst_pos, worst_rot = 0.0, 0.0
    for sample in SAMPLES:
        q = _q14(sample)
        for side in ARM_SIDES:
            ref = sample[side]
            frames = model.arm_frames(side, q[arm_slice(side)])
            for k, name in enumerate(URDF_JOINT_NAMES[arm_slice(side)]):
                pos_err = np.linalg.norm(frames[k, :3, 3] - ref["joints"][name]["position"])
                axis_err = _unit_angle_deg(
                    frames[k, :3, :3] @ model.joints[arm_slice(side)][k].axis, np.array(ref["joints"][name]["axis"])
                )
                assert pos_err <= POS_TOL_M and axis_err <= ROT_TOL_DEG, (sample["label"], name)
                worst_pos, worst_rot = max(worst_pos, pos_err), max(worst_rot, axis_err)
            for k, key in ((6, "T_yumi_body_link7"), (7, "T_yumi_body_gripper_base")):
                T_ref = np.array(ref[key])
                pos_err = np.linalg.norm(frames[k, :3, 3] - T_ref[:3, 3])
                rot_err = _angle_deg(frames[k, :3, :3], T_ref[:3, :3])
                assert pos_err <= POS_TOL_M and rot_err <= ROT_TOL_DEG, (sample["label"], key)
                worst_pos, worst_rot = max(worst_pos, pos_err), max(worst_rot, rot_err)
    log.warning(
        "YuMi FK vs reference: max position error %.3g m, max rotation/axis error %.3g deg", worst_pos, worst_rot
    )


def test_fk_joint_positions_and_axes_agree_with_arm_frames(model: YumiModel) -> None:
    q = _q14(SAMPLES[5])
    poses = model.fk(q)
    positions, axes = model.joint_positions(q), model.joint_axes(q)
    for side in ARM_SIDES:
        frames = model.arm_frames(side, q[arm_slice(side)])
        specs = model.joints[arm_slice(side)]
        for k, spec in enumerate(specs):
            np.testing.assert_allclose(poses[spec.child], frames[k], atol=1e-12)
        np.testing.assert_allclose(poses[FLANGE_LINK[side]], frames[7], atol=1e-12)
        np.testing.assert_allclose(positions[arm_slice(side)], frames[:7, :3, 3], atol=1e-12)
        ref_axes = [SAMPLES[5][side]["joints"][s.name]["axis"] for s in specs]
        np.testing.assert_allclose(axes[arm_slice(side)], ref_axes, atol=1e-9)


def test_batch_equals_single(model: YumiModel) -> None:
    rng = np.random.default_rng(7)
    Q = rng.uniform(LOWER_RAD[:7], UPPER_RAD[:7], size=(25, 7))
    for side in ARM_SIDES:
        batch = model.arm_frames_batch(side, Q)
        assert batch.shape == (25, 8, 4, 4)
        for q, frames in zip(Q, batch, strict=True):
            np.testing.assert_allclose(frames, model.arm_frames(side, q), atol=1e-14)
    assert model.arm_frames_batch("left", np.zeros((0, 7))).shape == (0, 8, 4, 4)


@pytest.mark.parametrize("seed", range(3))
def test_frames_are_rigid_and_origins_lie_on_their_axes(model: YumiModel, seed: int) -> None:
    """Rotating joint k moves neither frame k's origin nor any frame before it; all frames are in SE(3)."""
    rng = np.random.default_rng(seed)
    for side in ARM_SIDES:
        q = rng.uniform(LOWER_RAD[:7], UPPER_RAD[:7])
        frames = model.arm_frames(side, q)
        R = frames[:, :3, :3]
        np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
        np.testing.assert_array_equal(frames[:, 3], np.broadcast_to([0, 0, 0, 1.0], (8, 4)))
        for k in range(7):
            dq = np.zeros(7)
            dq[k] = rng.uniform(0.2, 1.0)
            moved = model.arm_frames(side, q + dq)
            np.testing.assert_allclose(moved[k, :3, 3], frames[k, :3, 3], atol=1e-12)
            np.testing.assert_allclose(moved[:k], frames[:k], atol=1e-12)
            assert np.linalg.norm(moved[7, :3, 3] - frames[7, :3, 3]) > 1e-4 or k == 6


def test_flange_is_7mm_along_link7_z(model: YumiModel) -> None:
    for side in ARM_SIDES:
        T = model.flange[side]
        np.testing.assert_allclose(T[:3, 3], [0, 0, 0.007], atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)


def _mirror_positions(frames: np.ndarray) -> np.ndarray:
    return frames[..., :3, 3] @ MIRROR_X_Z


def test_mirror_at_documented_poses(model: YumiModel) -> None:
    """Zero and ABB calibration pose: mirrored left == right (axes 1, 4, 6, 7 negated) within 1.4 mm, the
    asymmetry the reference documents (1.35 mm at the zero pose)."""
    calibration = np.deg2rad([0.0, -130.0, 135.0, 30.0, 0.0, 40.0, 0.0])  # chain order 1, 2, 7, 3, 4, 5, 6
    for q_left in (np.zeros(7), calibration):
        left = model.arm_frames("left", q_left)
        right = model.arm_frames("right", q_left * MIRROR_SIGN)
        err = np.linalg.norm(_mirror_positions(left) - right[:, :3, 3], axis=1)
        assert err.max() <= 1.4e-3
        for k in range(8):
            a_left = MIRROR_X_Z @ left[k, :3, 2]
            a_right = right[k, :3, 2] * (-1.0 if k < 7 and MIRROR_SIGN[k] > 0 else 1.0)
            assert _unit_angle_deg(a_left, a_right) < 0.25


def test_mirror_asymmetry_is_one_rigid_mount_offset(model: YumiModel) -> None:
    """For random in-limit poses the mirrored left arm equals the right arm up to ONE constant rigid motion
    (the joint-1 mount asymmetry, ~0.23 deg), so the chains beyond joint 1 are exact mirror images."""
    rng = np.random.default_rng(11)
    Q = rng.uniform(LOWER_RAD[:7], UPPER_RAD[:7], size=(300, 7))
    p_left = _mirror_positions(model.arm_frames_batch("left", Q)).reshape(-1, 3)
    p_right = model.arm_frames_batch("right", Q * MIRROR_SIGN)[..., :3, 3].reshape(-1, 3)
    c_left, c_right = p_left.mean(0), p_right.mean(0)
    rot, _ = Rotation.align_vectors(p_right - c_right, p_left - c_left)
    residual = np.linalg.norm(rot.apply(p_left - c_left) + c_right - p_right, axis=1)
    assert residual.max() < 1e-9
    assert 0.1 < np.degrees(rot.magnitude()) < 0.3
    assert np.linalg.norm(p_left - p_right, axis=1).max() < 2.5e-3


def test_general_axis_path_matches_z_fast_path(model: YumiModel, tmp_path: Path) -> None:
    """A URDF with every axis flipped to -z (Rodrigues path) and negated angles gives the same frames."""
    text = asset_path("models", "yumi", "yumi.urdf").read_text()
    assert text.count('<axis xyz="0.0 0.0 1.0" />') == 14
    flipped = tmp_path / "yumi_flipped.urdf"
    flipped.write_text(text.replace('<axis xyz="0.0 0.0 1.0" />', '<axis xyz="0 0 -1" />'))
    other = YumiModel.load(flipped)
    rng = np.random.default_rng(3)
    Q = rng.uniform(LOWER_RAD[:7], UPPER_RAD[:7], size=(10, 7))
    for side in ARM_SIDES:
        np.testing.assert_allclose(other.arm_frames_batch(side, -Q), model.arm_frames_batch(side, Q), atol=1e-12)
        np.testing.assert_allclose(other.arm_frames(side, -Q[0]), model.arm_frames(side, Q[0]), atol=1e-12)
