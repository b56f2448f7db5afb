"""Crop / letterbox transforms and the mirror permutation of flipped crops."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pose2robot.twins.human.joints import MIRROR_INDEX as SWAP
from pose2robot.twins.human.joints import HumanJoint as J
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


def test_warp_pads_with_grey() -> None:
    img = np.zeros((10, 10, 3), np.uint8)
    crop = warp(img, crop_transform(np.array([100.0, 100.0]), 10.0, 16), 16)
    assert np.all(crop == 114)
