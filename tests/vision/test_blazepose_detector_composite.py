"""Two people in one image (the committed composite of two synthetic renders, ``tests/vision/make_composite.py``):
the shipped BlazePose backend's skeleton belongs to one of them, never a mix, and a caller's box selects the
person in it, whichever side."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pose2robot.vision.blazepose.estimator import BlazePoseEstimator
from pose2robot.vision.estimator import make_estimator
from pose2robot.vision.image_io import read_image
from pose2robot.vision.training.blazepose.composite import MIXED_JOINTS, attribute, compose, person_tile
from pose2robot.vision.training.evaluate import _label_box

DATA = Path(__file__).resolve().parents[1] / "data" / "vision"
DOC = json.loads((DATA / "composite_bd.json").read_text())
KP, VIS = np.asarray(DOC["keypoints_2d_px"], float), np.asarray(DOC["visible"], bool)
#: PCK@0.2 against the chosen person; measured 0.93 (no box) and 0.86 / 0.79 (each box) at commit time
MIN_PCK = 0.6


@pytest.fixture(scope="module")
def image() -> np.ndarray:
    return read_image(DATA / "composite_bd.png")


@pytest.fixture(scope="module")
def est() -> Iterator[BlazePoseEstimator]:
    with make_estimator("blazepose", threads=1) as e:
        assert isinstance(e, BlazePoseEstimator) and e.first_crop == "detector"
        yield e


def test_the_detector_sees_both_people(est: BlazePoseEstimator, image: np.ndarray) -> None:
    det = est.people(image)
    assert len(det) == 2
    hips = det.keypoints[:, 0]
    assert {int(x > image.shape[1] / 2) for x in hips[:, 0]} == {0, 1}  # one each side


def test_the_skeleton_belongs_to_one_person(est: BlazePoseEstimator, image: np.ndarray) -> None:
    a = attribute(est.estimate(image).keypoints_2d_px, KP, VIS)
    assert not a.mixed and a.joints_on_other == 0, a
    assert a.pck[a.chosen] >= MIN_PCK and a.pck[1 - a.chosen] == 0.0, a


@pytest.mark.parametrize("person", [0, 1])
def test_a_box_selects_the_person_in_it(est: BlazePoseEstimator, image: np.ndarray, person: int) -> None:
    a = attribute(est.estimate(image, box=_label_box(KP[person], VIS[person])).keypoints_2d_px, KP, VIS)
    assert a.chosen == person and not a.mixed, a
    assert a.pck[person] >= MIN_PCK, a


def test_the_box_picks_the_other_person_than_the_prominent_one(est: BlazePoseEstimator, image: np.ndarray) -> None:
    prominent = attribute(est.estimate(image).keypoints_2d_px, KP, VIS).chosen
    other = 1 - prominent
    assert (
        attribute(est.estimate(image, box=_label_box(KP[other], VIS[other])).keypoints_2d_px, KP, VIS).chosen == other
    )


def test_attribution_flags_a_mixed_skeleton() -> None:
    mixed = KP[0].copy()
    mixed[[9, 10, 11, 12]] = KP[1][[9, 10, 11, 12]]  # four joints taken from the other person
    a = attribute(mixed, KP, VIS)
    assert a.chosen == 0 and a.joints_on_other >= MIXED_JOINTS and a.mixed
    b = attribute(KP[1], KP, VIS)
    assert b.chosen == 1 and b.pck == (0.0, 1.0) and not b.mixed


def test_composites_move_the_labels_with_the_pixels() -> None:
    rng = np.random.default_rng(1)
    img = np.zeros((100, 80, 3), np.uint8)
    kp = rng.uniform(20, 60, size=(15, 2))
    img[int(kp[0, 1]), int(kp[0, 0])] = 255  # a marked pixel at joint 0
    tile = person_tile(img, kp, np.ones(15, bool), size=64)
    pair = compose(tile, tile, gap=4)
    assert pair.image.shape == (64, 132, 3) and pair.keypoints_px.shape == (2, 15, 2)
    np.testing.assert_allclose(pair.keypoints_px[1], pair.keypoints_px[0] + [68, 0])
    for p in range(2):
        x, y = pair.keypoints_px[p, 0]
        patch = pair.image[int(round(y)) - 2 : int(round(y)) + 3, int(round(x)) - 2 : int(round(x)) + 3]
        assert patch.max() > 40  # the marked pixel (blurred by the resampling) sits where its label went
