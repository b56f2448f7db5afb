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
