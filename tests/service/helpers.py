"""Helpers of the service tests: a deterministic stand-in estimator, image encoding, app and error checks.

The API tests must not depend on how well the shipped CNN recognises people, so most of them inject
:class:`FakeEstimator` through ``create_app(estimator=...)``: it answers one fixed skeleton (the human twin
with the left arm raised forward, the right arm out to the side) for any image that is not blank, and
:class:`NoPersonDetected` for a blank one. ``test_real_estimator.py`` runs the shipped estimator.
"""

from __future__ import annotations

import cv2
import numpy as np
from fastapi.testclient import TestClient

from pose2robot.errors import NoPersonDetected
from pose2robot.service.app import create_app
from pose2robot.service.config import ServiceConfig
from pose2robot.twins.human.manual import set_joints
from pose2robot.twins.human.model import HumanTwin
from pose2robot.vision.result import PoseEstimate

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def fake_skeleton_m() -> np.ndarray:
    """(15, 3) body-frame skeleton: left arm flexed forward 70°, right arm abducted 60°, elbow bent."""
    pose = set_joints(HumanTwin.default().rest_pose(), {
        "left_elbow": {"euler_deg": [0, -70, 0]},
        "right_elbow": {"euler_deg": [-60, 0, 0]},
        "right_wrist": {"euler_deg": [0, -45, 0]},
    })  # fmt: skip
    return pose.positions_in_body_frame()


class FakeEstimator:
    """Stand-in with the estimator's interface; counts calls. Blank (constant) images -> NoPersonDetected."""

    name = "fake"

    def __init__(self) -> None:
        self.calls = 0
        self.boxes: list[object] = []  # the ``box`` of every call
        self.p_body_m = fake_skeleton_m()

    def estimate(self, rgb: np.ndarray, box: object = None) -> PoseEstimate:
        self.calls += 1
        self.boxes.append(box)
        h, w = rgb.shape[:2]
        if int(rgb.max()) == int(rgb.min()):
            raise NoPersonDetected(
                f"no person found in the {w}x{h} image (person score 0.00 < 0.5); "
                "use a photo showing one person, most of the body in view"
            )
        p = self.p_body_m
        scale = 0.45 * h / 1.8  # front view: image right = the person's left (+y), image up = +z
        kp = np.stack([w / 2 + p[:, 1] * scale, 0.55 * h - p[:, 2] * scale], axis=1)
        cam = np.stack([-p[:, 1], -p[:, 2], -p[:, 0]], axis=1)
        return PoseEstimate(p, kp, np.full(15, 0.9), 0.95, cam, self.name)

    def close(self) -> None:
        pass


def encode(rgb: np.ndarray, ext: str = ".jpg") -> bytes:
    ok, buf = cv2.imencode(ext, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return buf.tobytes()


def make_client(estimator=None, **config) -> TestClient:  # noqa: ANN001
    config.setdefault("token", TOKEN)
    return TestClient(create_app(ServiceConfig(**config), estimator=estimator))


def assert_error(response, status: int, type_: str, *words: str) -> str:  # noqa: ANN001
    """The response is the service's JSON error with this status and type, its message naming ``words``."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/json")
    body = response.json()
    assert set(body) == {"error"} and {"type", "message"} <= set(body["error"]) <= {"type", "message", "details"}, body
    assert body["error"]["type"] == type_, body
    message = body["error"]["message"]
    for word in words:
        assert word.lower() in message.lower(), f"{word!r} not in {message!r}"
    return message
