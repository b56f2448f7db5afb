"""The service with the shipped estimators (the default BlazePose, and PoseNet): whatever they recognise,
the API answers exactly what the Python API answers for the same bytes (no dependence on recognition
quality)."""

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

#: backend -> the name its estimates record (PoseNet keeps its former name, "ours").
RECORDED = {"blazepose": "blazepose", "posenet": "ours"}


@pytest.fixture(scope="module", params=sorted(RECORDED))
def real_estimator(request):
    from pose2robot.vision.estimator import make_estimator

    try:
        est = make_estimator(request.param)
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
    expected = map_skeleton(estimate.skeleton).robot_joints()  # with the hands where the backend gives them
    assert out["robot"]["joints"] == expected
    assert out["skeleton"]["backend"] == estimate.backend
    return out


def test_demo_photo_through_the_real_estimator(real_estimator):
    data = (Path(STATIC_DIR) / "demo.jpg").read_bytes()
    _api_equals_python(real_estimator, data)


def test_blank_image_through_the_real_estimator(real_estimator):
    _api_equals_python(real_estimator, encode(np.full((240, 320, 3), 127, np.uint8), ".png"))


def test_recorded_backend_names(real_estimator, request):
    """Each backend's estimates carry the name the verdict's thresholds are looked up by."""
    from pose2robot.verdict import THRESHOLDS

    data = (Path(STATIC_DIR) / "demo.jpg").read_bytes()
    estimate = real_estimator.estimate(decode_image(data))
    assert estimate.backend == RECORDED[request.node.callspec.params["real_estimator"]]
    assert estimate.backend in THRESHOLDS
