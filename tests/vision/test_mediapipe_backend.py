"""MediaPipe peer: landmark mapping (always) and a real run (only where mediapipe is installed)."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.errors import NoPersonDetected
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.mediapipe_backend import HEAD_TOP_FROM_EARS, landmarks_to_ours


def test_landmark_mapping() -> None:
    lm = np.arange(33 * 2, dtype=float).reshape(33, 2)
    ours = landmarks_to_ours(lm)
    np.testing.assert_allclose(ours[J.LEFT_WRIST], lm[15])
    np.testing.assert_allclose(ours[J.RIGHT_ANKLE], lm[28])
    np.testing.assert_allclose(ours[J.PELVIS], 0.5 * (lm[23] + lm[24]))
    np.testing.assert_allclose(ours[J.NECK], 0.5 * (lm[11] + lm[12]))
    ears = 0.5 * (lm[7] + lm[8])
    np.testing.assert_allclose(ours[J.HEAD], ears + HEAD_TOP_FROM_EARS * (ears - ours[J.NECK]))


def test_real_mediapipe_finds_nobody_in_a_blank_image() -> None:
    pytest.importorskip("mediapipe")
    from pose2robot.vision.mediapipe_backend import MediaPipeEstimator

    with MediaPipeEstimator() as est, pytest.raises(NoPersonDetected):
        est.estimate(np.full((200, 200, 3), 128, np.uint8))


def test_real_mediapipe_with_a_box_maps_back_to_image_pixels() -> None:
    """A person pasted into a larger canvas, found through a box: keypoints in the canvas' pixels."""
    pytest.importorskip("mediapipe")
    import json
    from pathlib import Path

    import cv2

    from pose2robot.vision.mediapipe_backend import MediaPipeEstimator

    data = Path(__file__).resolve().parents[1] / "data" / "vision"
    golden = json.loads((data / "golden.json").read_text())["people"]
    errors = []
    with MediaPipeEstimator() as est:
        for name in sorted(n for n, g in golden.items() if not g.get("no_person")):
            rgb = cv2.cvtColor(cv2.imread(str(data / f"{name}.png")), cv2.COLOR_BGR2RGB)
            h, w = rgb.shape[:2]
            canvas = np.full((h + 300, w + 400, 3), 90, np.uint8)
            canvas[200 : 200 + h, 300 : 300 + w] = rgb
            label = np.array(golden[name]["label_keypoints_2d_px"]) + [300, 200]
            (x0, y0), (x1, y1) = label.min(axis=0), label.max(axis=0)
            try:
                r = est.estimate(canvas, box=(x0, y0, x1, y1))
            except NoPersonDetected:
                continue  # MediaPipe misses some renders; not what this test checks
            errors.append(np.median(np.linalg.norm(r.keypoints_2d_px - label, axis=1)) / np.ptp(label, axis=0).max())
    assert errors, "MediaPipe found none of the golden people"
    assert max(errors) < 0.2
