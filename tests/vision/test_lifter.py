"""The 2D -> 3D lifter of the posenet backend (run time only): input normalisation, use in the estimator.

Its training (``pose2robot train-lifter``) was removed with PoseNet's (issue 12); the shipped lifter in
``weights/posenet.pt`` is what these tests run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from pose2robot.resources import asset_path
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.lifter import normalise_2d

DATA = Path(__file__).resolve().parents[1] / "data"


def test_normalisation_drops_translation_and_scale() -> None:
    kp = np.random.default_rng(0).uniform(0, 300, (15, 2))
    n = normalise_2d(kp)
    np.testing.assert_allclose(n[J.PELVIS], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sqrt(np.mean(np.sum(n**2, axis=1))), 1.0)
    np.testing.assert_allclose(normalise_2d(3.7 * kp + [40.0, -12.0]), n, atol=1e-12)


def test_the_shipped_lifter_gives_the_estimators_3d() -> None:
    """The shipped weights carry a lifter; the estimator's 3D is the lifter's answer to its 2D keypoints."""
    import cv2

    from pose2robot.vision.estimator import PoseEstimator
    from pose2robot.vision.runtime import LifterRunner, read_weights, weights_parts

    shipped = asset_path("weights", "posenet.pt")
    assert "lifter" in weights_parts(shipped)
    rgb = cv2.cvtColor(cv2.imread(str(DATA / "vision" / "person_a.png")), cv2.COLOR_BGR2RGB)
    with PoseEstimator(shipped, threads=1) as est:
        assert est.has_lifter
        res = est.estimate(rgb)
    lifter = LifterRunner(read_weights(shipped)["lifter"])
    np.testing.assert_allclose(res.joints_camera_m, lifter.run(res.keypoints_2d_px), atol=1e-6)


def test_without_a_lifter_the_cnn_head_gives_the_3d_and_lift_is_refused(tmp_path: Path) -> None:
    import cv2

    from pose2robot.errors import Pose2RobotError
    from pose2robot.vision.estimator import PoseEstimator

    state = torch.load(asset_path("weights", "posenet.pt"), weights_only=False)
    torch.save({k: v for k, v in state.items() if k != "lifter"}, tmp_path / "plain.pt")
    rgb = cv2.cvtColor(cv2.imread(str(DATA / "vision" / "person_a.png")), cv2.COLOR_BGR2RGB)
    with PoseEstimator(tmp_path / "plain.pt", threads=1) as est, PoseEstimator(threads=1) as lifted:
        assert not est.has_lifter
        assert np.abs(est.estimate(rgb).joints_camera_m - lifted.estimate(rgb).joints_camera_m).max() > 1e-3
        with pytest.raises(Pose2RobotError, match="ships no lifter"):
            est.lift(np.zeros((15, 2)))
