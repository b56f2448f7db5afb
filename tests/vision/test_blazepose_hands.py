"""BlazePose hand landmarks -> the skeleton's hand points: body frame, visibility threshold, JSON."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.twins.human.frames import to_body_frame
from pose2robot.twins.human.hands import hand_frame
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import parse_skeleton_json
from pose2robot.vision.blazepose.hands import HAND_LANDMARKS, HAND_MIN_VISIBILITY, hands_in_body_frame
from pose2robot.vision.result import PoseEstimate


def _scene(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joints in camera axes, the same in the body frame, world landmarks (39, 3) whose hands are known
    offsets in the body frame (index, pinky, thumb around a hand pointing down, palm forward), rotation."""
    rng = np.random.default_rng(seed)
    body = HumanTwin.default().rest_positions_m.copy()
    r = Rotation.random(random_state=rng).as_matrix()  # body frame -> camera axes
    cam = body @ r.T
    world = rng.normal(size=(39, 3))
    offsets = {"left": np.array([[0, 0.03, -0.15], [0, -0.03, -0.14], [0.02, 0.05, -0.06]]),
               "right": np.array([[0, -0.03, -0.15], [0, 0.03, -0.14], [0.02, -0.05, -0.06]])}  # fmt: skip
    for side, (w, pts) in HAND_LANDMARKS.items():
        world[w] = rng.normal(size=3)  # the landmark wrist need not sit on our wrist joint
        world[list(pts)] = world[w] + offsets[side] @ r.T / 2.0  # landmarks at half the joints' scale
    return cam, to_body_frame(cam), world, r, np.stack([offsets["left"], offsets["right"]])


def test_hands_land_on_our_wrists_in_the_body_frame() -> None:
    cam, body, world, _, offsets = _scene(0)
    hands = hands_in_body_frame(world, np.full(39, 5.0), cam, body, scale=2.0)
    assert set(hands) == {"left", "right"}
    for k, (side, wrist) in enumerate((("left", J.LEFT_WRIST), ("right", J.RIGHT_WRIST))):
        np.testing.assert_allclose(hands[side], body[wrist] + offsets[k], atol=1e-9)
        # hand down, palm forward, in the body frame
        np.testing.assert_allclose(hand_frame(side, body[wrist], hands[side])[:, 2], [1, 0, 0], atol=0.2)


def test_hands_below_the_visibility_threshold_are_omitted() -> None:
    cam, body, world, _, _ = _scene(1)
    logit = np.full(39, 5.0)
    threshold_logit = np.log(HAND_MIN_VISIBILITY / (1 - HAND_MIN_VISIBILITY))
    logit[HAND_LANDMARKS["right"][1][2]] = threshold_logit - 0.1  # right thumb just below
    assert set(hands_in_body_frame(world, logit, cam, body, 2.0)) == {"left"}
    logit[HAND_LANDMARKS["left"][0]] = -3.0  # left wrist landmark unseen
    assert hands_in_body_frame(world, logit, cam, body, 2.0) == {}


def test_degenerate_hand_is_omitted_not_raised() -> None:
    cam, body, world, _, _ = _scene(2)
    w, pts = HAND_LANDMARKS["left"]
    world[list(pts)] = world[w] + np.array([[0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.3]])  # in line with the wrist
    assert set(hands_in_body_frame(world, np.full(39, 5.0), cam, body, 1.0)) == {"right"}


def test_estimate_json_carries_hands_into_the_skeleton() -> None:
    cam, body, world, _, _ = _scene(3)
    hands = hands_in_body_frame(world, np.full(39, 5.0), cam, body, 2.0)
    est = PoseEstimate(body, np.zeros((15, 2)), np.ones(15), 0.9, cam, "blazepose", hands)
    doc = est.to_json()
    assert set(doc["hands"]) == {"left", "right"}
    again = parse_skeleton_json(doc)
    for side in hands:
        np.testing.assert_allclose(again.hands_m[side], hands[side], atol=1e-5)
    assert "hands" not in PoseEstimate(body, np.zeros((15, 2)), np.ones(15), 0.9, cam).to_json()
