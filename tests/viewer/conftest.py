"""Shared fixtures: seeded skeletons (twin poses in arbitrary frames and scales) and their transfers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.pipeline import Pipeline
from pose2robot.twins.human.model import N_JOINTS, HumanTwin


def random_skeleton(seed: int, amplitude_rad: float = 0.6) -> np.ndarray:
    """A (15, 3) skeleton: the twin with random joint rotations, then a random rigid motion and scale
    (so it sits in an arbitrary frame, like a skeleton file may)."""
    rng = np.random.default_rng(seed)
    r_local = Rotation.from_rotvec(rng.normal(0.0, amplitude_rad / 2, (N_JOINTS, 3))).as_matrix()
    r_local[0] = np.eye(3)
    p, _ = HumanTwin.default().forward_kinematics(r_local)
    R = Rotation.random(random_state=seed).as_matrix()
    return rng.uniform(0.5, 2.0) * p @ R.T + rng.normal(0.0, 2.0, 3)


@pytest.fixture(params=[0, 1, 2])
def skeleton(request) -> np.ndarray:
    return random_skeleton(request.param)


@pytest.fixture
def transfer(skeleton):
    return Pipeline().from_skeleton(skeleton)


def pytest_configure(config) -> None:
    # `import meshcat` imports its server module, which imports a deprecated pyzmq module (meshcat 0.3.2)
    config.addinivalue_line("filterwarnings", "ignore:zmq.eventloop.ioloop is deprecated:DeprecationWarning")
