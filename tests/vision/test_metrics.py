"""PCK (LSP convention), MPJPE, PA-MPJPE and the camera -> body frame change."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.skeleton import validate_positions
from pose2robot.vision.metrics import mpjpe, pa_mpjpe, pck, pck_hits, procrustes_align
from pose2robot.vision.skeleton3d import (
    NOMINAL_STATURE_CHAIN_M,
    body_rotation,
    camera_to_body,
    normalise_root_relative,
    stature_chain,
)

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


@pytest.mark.parametrize("seed", range(4))
def test_pa_mpjpe_removes_similarity_transforms(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rot = Rotation.random(random_state=seed).as_matrix()
    pred = 1.7 * STANDING @ rot.T + rng.normal(size=3)
    np.testing.assert_allclose(procrustes_align(pred, STANDING), STANDING, atol=1e-9)
    assert pa_mpjpe(pred[None], STANDING[None]) < 1e-9
    assert mpjpe(pred[None], STANDING[None]) > 0.05


def test_mpjpe_is_root_aligned_and_in_input_units() -> None:
    shifted = STANDING + [1.0, 2.0, 3.0]
    assert mpjpe(shifted[None], STANDING[None]) == pytest.approx(0.0, abs=1e-12)
    moved = STANDING.copy()
    moved[J.HEAD] += [0.15, 0, 0]
    assert mpjpe(moved[None], STANDING[None]) == pytest.approx(0.01)


def test_body_frame_of_a_standing_person_is_identity() -> None:
    np.testing.assert_allclose(body_rotation(STANDING), np.eye(3), atol=0.02)
    validate_positions(camera_to_body(STANDING))


@pytest.mark.parametrize("seed", range(4))
def test_body_frame_is_independent_of_the_camera(seed: int) -> None:
    rot = Rotation.random(random_state=seed).as_matrix()
    cam = STANDING @ rot.T + [0.3, -0.2, 4.0]
    np.testing.assert_allclose(camera_to_body(cam), camera_to_body(STANDING), atol=1e-9)


def test_facing_the_camera_gives_forward_towards_it() -> None:
    """A person facing an OpenCV camera: body x (forward) points to -z_cam, body y (left) to +x_cam."""
    r_cam_body = np.array([[0, 1, 0], [0, 0, -1], [-1, 0, 0]], dtype=float)  # columns: body x, y, z in cam
    cam = STANDING @ r_cam_body.T + [0, 0, 3]
    np.testing.assert_allclose(body_rotation(cam), r_cam_body, atol=0.02)


def test_normalise_to_nominal_stature() -> None:
    rel = normalise_root_relative(2.0 * STANDING + 5.0)
    assert stature_chain(rel) == pytest.approx(NOMINAL_STATURE_CHAIN_M)
    np.testing.assert_allclose(rel[J.PELVIS], 0.0)
