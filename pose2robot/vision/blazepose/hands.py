"""BlazePose's hand landmarks -> the skeleton's optional hand points (``twins/human/hands.py``). Pure numpy.

BlazePose keeps, per hand, landmarks 15/16 (wrist), 17/18 (pinky), 19/20 (index) and 21/22 (thumb), the
person's own left first, in image px and as world landmarks (metres, camera axes once the crop rotation is
undone). A hand is reported only when all four of its landmarks have a visibility of at least
:data:`HAND_MIN_VISIBILITY` (MediaPipe's usual 0.5) and their geometry gives a hand frame; otherwise it is
omitted, and the mapping keeps that arm's wrist as without hands.

The hand points are placed the way the joints are (``skeleton3d``): the world landmarks relative to the
landmark wrist, scaled like the joints to the nominal stature and turned into the body frame, then attached
to our wrist joint (the fine-tuned joint head and the landmark head differ by a few cm; only the hand's
directions from the wrist matter to the twin).
"""

from __future__ import annotations

import numpy as np

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.frames import body_frame
from pose2robot.twins.human.hands import validate_hands
from pose2robot.twins.human.joints import ARM_JOINTS

#: Least visibility (sigmoid of the landmark's visibility logit) of a hand's four landmarks for it to count.
HAND_MIN_VISIBILITY = 0.5
#: Landmark indices per side: wrist and the hand points in ``twins.human.hands.HAND_POINTS`` order.
HAND_LANDMARKS: dict[str, tuple[int, tuple[int, int, int]]] = {
    "left": (15, (19, 17, 21)),  # wrist; index, pinky, thumb
    "right": (16, (20, 18, 22)),
}


def hand_visibility(visibility_logit: np.ndarray) -> dict[str, float]:
    """Side -> the least visibility of the hand's four landmarks, from the (39,) visibility logits."""
    p = 1.0 / (1.0 + np.exp(-np.asarray(visibility_logit, np.float64)))
    return {side: float(min(p[w], *p[list(pts)])) for side, (w, pts) in HAND_LANDMARKS.items()}


def hands_in_body_frame(
    world_cam_m: np.ndarray,
    visibility_logit: np.ndarray,
    joints_cam_m: np.ndarray,
    joints_body_m: np.ndarray,
    scale: float,
    min_visibility: float = HAND_MIN_VISIBILITY,
) -> dict[str, np.ndarray]:
    """Side -> (3, 3) hand points (index, pinky, thumb) in the body frame of ``joints_body_m`` (15, 3), for
    the hands seen well enough. ``world_cam_m`` (39, 3): world landmarks in camera axes; ``joints_cam_m``
    (15, 3): the same joints in camera axes, whose body frame (``frames.body_frame``, the one
    ``skeleton3d.camera_to_body`` turns the joints into) turns the hands too; ``scale``: the factor of the
    world landmarks to the nominal stature."""
    r_cam_body = body_frame(np.asarray(joints_cam_m, np.float64))
    seen = hand_visibility(visibility_logit)
    out: dict[str, np.ndarray] = {}
    size = float(np.max(np.linalg.norm(joints_body_m - joints_body_m.mean(axis=0), axis=1)))
    for side, (w, pts) in HAND_LANDMARKS.items():
        if seen[side] < min_visibility:
            continue
        rel = (np.asarray(world_cam_m[list(pts)], np.float64) - world_cam_m[w]) * scale
        points = joints_body_m[ARM_JOINTS[side][2]] + rel @ r_cam_body
        try:
            out.update(validate_hands(joints_body_m, {side: points}, size))
        except InvalidSkeleton:
            continue  # a degenerate hand (points in line with the wrist): not seen well enough either
    return out
