"""Shared fixtures: seeded skeletons, a stand-in pose estimator, image files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from pose2robot.errors import NoPersonDetected
from pose2robot.twins.human.model import N_JOINTS, HumanTwin
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.vision.result import PoseEstimate


def pytest_configure(config) -> None:
    # `import meshcat` imports its server module, which imports a deprecated pyzmq module (meshcat 0.3.2)
    config.addinivalue_line("filterwarnings", "ignore:zmq.eventloop.ioloop is deprecated:DeprecationWarning")


def twin_pose_skeleton(seed: int, amplitude_rad: float = 0.6) -> np.ndarray:
    """A (15, 3) skeleton that is a pose of the twin itself (random joint rotations), body frame, metres."""
    rng = np.random.default_rng(seed)
    r_local = Rotation.from_rotvec(rng.normal(0.0, amplitude_rad / 2, (N_JOINTS, 3))).as_matrix()
    r_local[0] = np.eye(3)
    return HumanTwin.default().forward_kinematics(r_local)[0]


def moved(p: np.ndarray, seed: int) -> np.ndarray:
    """The same skeleton in another rigid frame and at another scale."""
    rng = np.random.default_rng(seed + 1000)
    return rng.uniform(0.5, 3.0) * p @ Rotation.random(random_state=seed).as_matrix().T + rng.normal(0, 2, 3)


class FakeEstimator:
    """Stand-in for vision.estimator backends (same protocol): any image with content shows the given
    skeleton; a flat image has no person. Keypoints: the skeleton's x-z projection scaled into the image."""

    name = "fake"

    def __init__(self, skeleton_m: np.ndarray) -> None:
        self.skeleton_m = np.asarray(skeleton_m, dtype=float)
        self.closed = False

    def __enter__(self) -> FakeEstimator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.closed = True

    def estimate(self, rgb: np.ndarray) -> PoseEstimate:
        if float(np.std(rgb)) < 1.0:
            raise NoPersonDetected("no person found in the image (flat test image)")
        h, w = rgb.shape[:2]
        p = self.skeleton_m
        uv = np.stack([w / 2 - p[:, 1] * w / 2.5, h / 2 - p[:, 2] * h / 2.5], axis=1)
        return PoseEstimate(p, uv, np.ones(15), 0.9, p, backend=self.name)


@pytest.fixture
def images(tmp_path):
    """Paths of a textured image ("person"), a flat image (no person) and a corrupt file."""
    rng = np.random.default_rng(0)
    person = tmp_path / "person.png"
    Image.fromarray(rng.integers(0, 255, (120, 90, 3), dtype=np.uint8)).save(person)
    flat = tmp_path / "flat.png"
    Image.fromarray(np.full((64, 64, 3), 128, dtype=np.uint8)).save(flat)
    corrupt = tmp_path / "corrupt.jpg"
    corrupt.write_bytes(b"not an image")
    return {"person": person, "flat": flat, "corrupt": corrupt}


def write_skeleton(path, p: np.ndarray, units: str = "m") -> None:
    doc = Skeleton(p).to_json()
    if units == "mm":
        doc = {"joints": {k: [1000 * v for v in xyz] for k, xyz in doc["joints"].items()}, "units": "mm"}
    path.write_text(json.dumps(doc))
