"""The vision stage's 3D conventions: nominal stature, camera joints -> the body frame of twins/human/frames."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.twins.human.frames import body_frame
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import validate_positions
from pose2robot.vision.skeleton3d import NOMINAL_STATURE_CHAIN_M, camera_to_body, normalise_root_relative, stature_chain

REST = HumanTwin.default().rest_positions_m


def test_normalise_to_nominal_stature() -> None:
    rel = normalise_root_relative(2.0 * REST + 5.0)
    assert stature_chain(rel) == pytest.approx(NOMINAL_STATURE_CHAIN_M)
    np.testing.assert_allclose(rel[J.PELVIS], 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_camera_to_body_is_the_body_frame_of_the_camera_joints(seed: int) -> None:
    cam = REST @ Rotation.random(random_state=seed).as_matrix().T + [0.3, -0.2, 4.0]
    body = camera_to_body(cam)
    validate_positions(body)
    np.testing.assert_allclose(body, REST - REST[J.PELVIS], atol=1e-12)
    np.testing.assert_allclose(body, (cam - cam[J.PELVIS]) @ body_frame(cam), atol=1e-15)
