"""pose2robot.metrics: PCK (LSP convention), every MPJPE by its alignment, joint errors on the twin, type I."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.mapping.accuracy import normalised_samples
from pose2robot.metrics import (
    ANGLE_JOINTS,
    joint_errors_twin,
    mpjpe,
    mpjpe_body_frame,
    mpjpe_root,
    pa_mpjpe,
    pck,
    pck_hits,
    procrustes_align,
    skeleton_chest_arms,
    type_i,
)
from pose2robot.twins.human.frames import align_to_twin
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.model import HumanTwin

#: A standing person in the body frame (x forward, y left, z up), metres.
STANDING = np.array([
    [0, 0, 0], [0, 0, 0.52], [0, 0, 0.78], [0, 0.19, 0.48], [0, 0.22, 0.20], [0.05, 0.22, -0.05],
    [0, -0.19, 0.48], [0, -0.22, 0.20], [0.05, -0.22, -0.05], [0, 0.09, -0.02], [0.02, 0.09, -0.44],
    [0, 0.09, -0.86], [0, -0.09, -0.02], [0.02, -0.09, -0.44], [0, -0.09, -0.86],
], dtype=float)  # fmt: skip


def test_pck_threshold_is_a_fifth_of_the_torso() -> None:
    label = np.zeros((1, 15, 2))
    label[0, J.RIGHT_SHOULDER] = [0, 0]
    label[0, J.LEFT_HIP] = [30, 40]  # torso 50 px -> threshold 10 px
    pred = label.copy()
    pred[0, J.LEFT_WRIST] += [9.9, 0]
    pred[0, J.RIGHT_WRIST] += [0, 10.1]
    hits = pck_hits(pred, label, np.ones((1, 15), bool))
    assert hits[0, J.LEFT_WRIST] == 1 and hits[0, J.RIGHT_WRIST] == 0
    assert pck(pred, label, np.ones((1, 15), bool)) == pytest.approx(14 / 15)


def test_pck_ignores_invisible_joints() -> None:
    label = np.random.default_rng(0).uniform(0, 100, (3, 15, 2))
    pred = label + 1000.0
    vis = np.zeros((3, 15), bool)
    vis[:, J.NECK] = True
    pred[:, J.NECK] = label[:, J.NECK]
    assert pck(pred, label, vis) == 1.0


def _moved(p: np.ndarray, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(0.5, 3.0) * p @ Rotation.random(random_state=seed).as_matrix().T + rng.normal(size=3)


@pytest.mark.parametrize("seed", range(4))
def test_pa_mpjpe_removes_similarity_transforms(seed: int) -> None:
    pred = _moved(STANDING, seed)
    np.testing.assert_allclose(procrustes_align(pred, STANDING), STANDING, atol=1e-9)
    assert pa_mpjpe(pred[None], STANDING[None]) < 1e-9
    assert mpjpe_root(pred[None], STANDING[None]) > 0.05


def test_mpjpe_root_is_root_aligned_over_all_15_joints_in_input_units() -> None:
    shifted = STANDING + [1.0, 2.0, 3.0]
    assert mpjpe_root(shifted[None], STANDING[None]) == pytest.approx(0.0, abs=1e-12)
    assert mpjpe(shifted[None], STANDING[None]) == pytest.approx(np.sqrt(14.0))  # as given: not aligned
    moved = STANDING.copy()
    moved[J.HEAD] += [0.15, 0, 0]
    assert mpjpe_root(moved[None], STANDING[None]) == pytest.approx(0.01)  # 0.15 m / 15 joints


@pytest.mark.parametrize("seed", range(4))
def test_mpjpe_body_frame_ignores_the_skeletons_frames(seed: int) -> None:
    other = STANDING.copy()
    other[J.LEFT_WRIST] += [0.3, 0.0, 0.0]  # a limb error stays; the rigid motion does not
    turned = (other - other[J.PELVIS]) @ Rotation.random(random_state=seed).as_matrix().T + [0.0, 1.0, 2.0]
    assert mpjpe_body_frame(turned[None], STANDING[None]) == pytest.approx(0.02)
    assert mpjpe_root(turned[None], STANDING[None]) > 0.02


@pytest.mark.parametrize("seed", range(3))
def test_joint_errors_twin_compare_any_frames_and_scales(seed: int) -> None:
    p = STANDING.copy()
    gt = STANDING.copy()
    gt[J.HEAD] += [0.05, 0.0, 0.0]
    err = joint_errors_twin(_moved(p, seed), _moved(gt, seed + 10))
    assert set(err.position_mm) == set(JOINT_NAMES) and err.position_mm["pelvis"] == pytest.approx(0.0, abs=1e-9)
    assert set(err.segment_direction_deg) == set(JOINT_NAMES) - {"pelvis"}
    assert set(err.joint_angle_deg) == {JOINT_NAMES[j] for j, _ in ANGLE_JOINTS}
    expected_mm = 1000.0 * mpjpe(align_to_twin(p), align_to_twin(gt))
    assert err.mpjpe_twin_mm == pytest.approx(expected_mm) and err.mpjpe_twin_mm > 1.0
    assert err.mpjpe_twin_mm == pytest.approx(np.mean(list(err.position_mm.values())))
    assert err.to_json()["mpjpe_twin_mm"] == err.mpjpe_twin_mm
    same = joint_errors_twin(p, gt)  # the figures do not depend on the frames or scales given
    for name, mm in same.position_mm.items():
        assert err.position_mm[name] == pytest.approx(mm, abs=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_type_i_of_the_same_pose_is_100_and_frame_free(seed: int) -> None:
    twin = HumanTwin.default()
    rest = twin.rest_positions_m
    assert type_i(_moved(rest, seed), skeleton_chest_arms(rest)).mean_pct == pytest.approx(100.0, abs=1e-9)
    bent = rest.copy()
    bent[J.LEFT_WRIST] = bent[J.LEFT_ELBOW] + [0.25, 0.0, 0.0]  # forearm forward: 90 deg off
    acc = type_i(_moved(rest, seed), skeleton_chest_arms(_moved(bent, seed + 5)))
    assert acc.right.accuracy_pct == pytest.approx(100.0, abs=1e-9)
    dist = np.linalg.norm(normalised_samples(skeleton_chest_arms(rest)["left"])
                          - normalised_samples(skeleton_chest_arms(bent)["left"]), axis=1)  # fmt: skip
    assert acc.left.error_pct == pytest.approx(dist.sum() / 30.0 * 100.0)
    assert acc.left.forearm_direction_error_deg == pytest.approx(90.0)
