"""The service with the shipped estimator (our CNN): whatever it recognises, the API answers exactly what
the Python API answers for the same bytes (no dependence on recognition quality)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.mapping.retarget import map_skeleton
from pose2robot.service.app import STATIC_DIR
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.vision.image_io import decode_image

from .helpers import assert_error, encode, make_client


@pytest.fixture(scope="module")
def real_estimator():
    from pose2robot.vision.estimator import PoseEstimator

    try:
        est = PoseEstimator()
    except Pose2RobotError as exc:
        pytest.skip(f"shipped estimator not available: {exc}")
    yield est
    est.close()


def _api_equals_python(estimator, data: bytes) -> dict | None:  # noqa: ANN001
    with make_client(estimator) as c:
        r = c.post("/api/transfers", files={"image": ("photo", data)})
    try:
        estimate = estimator.estimate(decode_image(data))
    except NoPersonDetected:
        assert_error(r, 422, "NoPersonDetected", "no person")
        return None
    assert r.status_code == 200, r.text
    out = r.json()
    p = np.array([out["skeleton"]["joints"][n] for n in JOINT_NAMES])
    np.testing.assert_allclose(p, estimate.joints_body_m, atol=1e-5)  # JSON rounds to 1e-5 m
    expected = map_skeleton(estimate.joints_body_m).robot_joints()
    assert out["robot"]["joints"] == expected
    assert out["skeleton"]["backend"] == "ours"
    return out


def test_demo_photo_through_the_real_estimator(real_estimator):
    data = (Path(STATIC_DIR) / "demo.jpg").read_bytes()
    _api_equals_python(real_estimator, data)


def test_blank_image_through_the_real_estimator(real_estimator):
    _api_equals_python(real_estimator, encode(np.full((240, 320, 3), 127, np.uint8), ".png"))
