"""Crop / letterbox transforms and the augmentation's label bookkeeping."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.augment import SWAP, AugmentConfig, positive_sample, procedural_negative, role_config
from pose2robot.vision.geometry import (
    apply_affine,
    crop_transform,
    from_normalised,
    invert_affine,
    letterbox_transform,
    person_box,
    to_normalised,
    warp,
    warp_downscale,
)


def _dot_image(points: np.ndarray, h: int, w: int) -> np.ndarray:
    img = np.zeros((h, w, 3), np.uint8)
    for k, (x, y) in enumerate(points):
        cv2.circle(img, (int(round(x)), int(round(y))), 3, (255, 10 * k, 0), -1)
    return img


@pytest.mark.parametrize("rot,flip", [(0.0, False), (30.0, False), (-20.0, True), (90.0, True)])
def test_crop_transform_round_trip_and_centre(rot: float, flip: bool) -> None:
    a = crop_transform(np.array([50.0, 70.0]), 80.0, 128, rot, flip)
    pts = np.random.default_rng(0).uniform(0, 200, (20, 2))
    np.testing.assert_allclose(apply_affine(invert_affine(a), apply_affine(a, pts)), pts, atol=1e-9)
    np.testing.assert_allclose(apply_affine(a, np.array([50.0, 70.0])), [63.5, 63.5], atol=1e-9)
    assert np.isclose(abs(np.linalg.det(a[:, :2])), (128 / 80) ** 2)


def test_letterbox_fits_whole_image_centred() -> None:
    a = letterbox_transform(100, 200, 128)  # wide image: width fills the square
    corners = np.array([[-0.5, -0.5], [199.5, 99.5]])
    np.testing.assert_allclose(apply_affine(a, corners), [[-0.5, 31.5], [127.5, 95.5]], atol=1e-9)


def test_normalised_units_round_trip() -> None:
    p = np.array([[-0.5, 127.5], [63.5, 0.0]])
    np.testing.assert_allclose(to_normalised(p, 128)[0], [0.0, 1.0])
    np.testing.assert_allclose(from_normalised(to_normalised(p, 128), 128), p)


@pytest.mark.parametrize("side", [600.0, 2000.0])
def test_warp_downscale_keeps_geometry(side: float) -> None:
    """A bright dot lands where the affine maps it, also on the pre-shrunk (anti-aliased) path."""
    img = np.zeros((2400, 2400, 3), np.uint8)
    cv2.circle(img, (1300, 900), int(side / 40), (255, 255, 255), -1)
    a = crop_transform(np.array([1200.0, 1100.0]), side, 128)
    crop = warp_downscale(img, a, 128).astype(float)[..., 0]
    ys, xs = np.nonzero(crop > 0)
    centroid = np.array([np.average(xs, weights=crop[ys, xs]), np.average(ys, weights=crop[ys, xs])])
    np.testing.assert_allclose(centroid, apply_affine(a, np.array([1300.0, 900.0])), atol=0.6)


def test_person_box_uses_confident_points() -> None:
    kp = np.array([[10.0, 10.0], [30.0, 50.0], [500.0, 500.0]])
    box = person_box(kp, np.array([1.0, 1.0, 0.0]))
    np.testing.assert_allclose(box.centre_px, [20.0, 30.0])
    assert box.size_px == 40.0


def test_swap_is_an_involution_that_exchanges_sides() -> None:
    assert np.array_equal(SWAP[SWAP], np.arange(15))
    assert SWAP[J.LEFT_WRIST] == J.RIGHT_WRIST and SWAP[J.PELVIS] == J.PELVIS


@pytest.mark.parametrize("role", ["both", "find", "refine"])
@pytest.mark.parametrize("seed", range(6))
def test_positive_sample_labels_follow_the_pixels(seed: int, role: str) -> None:
    """Every label of an augmented crop (each role's preset) sits on the dot drawn at that joint in the source."""
    rng = np.random.default_rng(seed)
    kp = rng.uniform(60, 180, (15, 2))
    img = _dot_image(kp, 240, 240)
    cfg = role_config(role)
    s = positive_sample(rng, cfg, img, kp, np.ones(15, bool), joints_3d=rng.normal(size=(15, 3)))
    px = from_normalised(s.coords, cfg.input_size)
    for j in np.nonzero(s.visible)[0]:
        x, y = np.clip(np.round(px[j]).astype(int), 0, cfg.input_size - 1)
        assert s.image[y, x].max() > 60, f"joint {j} label is off its dot"


def test_whole_image_samples_are_letterboxed_images() -> None:
    """p_whole = 1: the crop shows the whole (non-square) image at about the letterbox scale."""
    rng = np.random.default_rng(3)
    h, w = 150, 300
    kp = rng.uniform([120, 50], [180, 100], (15, 2))
    cfg = AugmentConfig(p_whole=1.0, p_rotate=0.0, p_flip=0.0)
    for _ in range(5):
        s = positive_sample(rng, cfg, _dot_image(kp, h, w), kp, np.ones(15, bool))
        box_side = np.ptp(s.coords, axis=0).max()
        # the letterbox shrinks the 300 px side to the crop: the keypoint box keeps its share (+-15 % jitter)
        assert 0.8 * np.ptp(kp, axis=0).max() / w < box_side < 1.2 * np.ptp(kp, axis=0).max() / w
        assert s.visible.all()


def test_unknown_role_is_refused() -> None:
    with pytest.raises(ValueError, match="valid: both, find, refine"):
        role_config("detect")


def test_flip_mirrors_3d_and_swaps_sides() -> None:
    rng = np.random.default_rng(1)
    kp = rng.uniform(60, 180, (15, 2))
    j3 = rng.normal(size=(15, 3))
    cfg = AugmentConfig(p_rotate=0.0, p_flip=1.0)
    s = positive_sample(rng, cfg, _dot_image(kp, 240, 240), kp, np.ones(15, bool), j3)
    np.testing.assert_allclose(s.joints_3d, j3[SWAP] * [-1, 1, 1], atol=1e-6)
    # an in-plane rotation turns x, y about the optical axis: norms and depths unchanged
    s = positive_sample(
        rng, AugmentConfig(p_rotate=1.0, p_flip=0.0), _dot_image(kp, 240, 240), kp, np.ones(15, bool), j3
    )
    np.testing.assert_allclose(np.linalg.norm(s.joints_3d, axis=1), np.linalg.norm(j3, axis=1), rtol=1e-5)
    np.testing.assert_allclose(s.joints_3d[:, 2], j3[:, 2], rtol=1e-6)


def test_procedural_negatives_are_images() -> None:
    rng = np.random.default_rng(0)
    for _ in range(12):
        img = procedural_negative(rng, 128)
        assert img.shape == (128, 128, 3) and img.dtype == np.uint8


def test_warp_pads_with_grey() -> None:
    img = np.zeros((10, 10, 3), np.uint8)
    crop = warp(img, crop_transform(np.array([100.0, 100.0]), 10.0, 16), 16)
    assert np.all(crop == 114)
