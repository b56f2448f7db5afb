"""BlazePose's landmarks -> our 15 joints, and MediaPipe's crop (ROI) convention. Pure numpy.

Landmarks 0-32 are the body (MediaPipe's order: 11/12 shoulders, 13/14 elbows, 15/16 wrists, 23/24 hips,
25/26 knees, 27/28 ankles, 7/8 ears, ...; the person's own left first); 33-38 are auxiliary: 33 the ROI
centre (mid-hips) and 34 the ROI scale point, as MediaPipe uses them to crop the next frame.

Our joints are a *linear* map of the 33 body landmarks (:data:`TO_OURS`, 15 x 39), the same rule as the
MediaPipe backend (:func:`pose2robot.vision.mediapipe_backend.landmarks_to_ours`: mid-hips, mid-shoulders,
head top extrapolated from the ears, which BlazePose lacks). Being linear, it also initialises new heads
for our joints exactly from the imported ones (:mod:`.heads`).

ROI (MediaPipe's ``pose_detection_to_roi`` / ``pose_landmarks_to_roi``): a square centred on the mid-hips,
rotated so that the body's axis points up in the crop, side ``scale x 2 r`` with ``r`` the radius of the
circle about the centre that holds the body, ``scale`` = 1.25.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.blazepose.network import N_BODY_LANDMARKS, N_LANDMARKS
from pose2robot.vision.mediapipe_backend import landmarks_to_ours

ROI_SCALE = 1.25
ROI_CENTRE, ROI_SCALE_POINT = 33, 34
LEFT_HIP, RIGHT_HIP, LEFT_SHOULDER, RIGHT_SHOULDER = 23, 24, 11, 12

#: (15, 39): our joints = TO_OURS @ landmarks (the auxiliary 33-38 get weight 0).
TO_OURS: np.ndarray = np.hstack(
    [landmarks_to_ours(np.eye(N_BODY_LANDMARKS)), np.zeros((15, N_LANDMARKS - N_BODY_LANDMARKS))]
)


def to_ours(landmarks: np.ndarray) -> np.ndarray:
    """(..., 39, D) landmarks -> (..., 15, D) joints in HumanJoint order."""
    return np.einsum("jl,...ld->...jd", TO_OURS, landmarks)


def visibility_to_ours(visibility_logit: np.ndarray) -> np.ndarray:
    """(..., 39) visibility logits -> (..., 15) confidences in [0, 1]: each direct joint's own; the derived
    ones (pelvis, neck, head) the least visible of the landmarks they come from."""
    p = 1.0 / (1.0 + np.exp(-np.asarray(visibility_logit, np.float64)))
    out = np.empty(p.shape[:-1] + (15,))
    for j in range(15):
        used = np.nonzero(TO_OURS[j] != 0)[0]
        out[..., j] = p[..., used].min(axis=-1)
    return out


@dataclass(frozen=True)
class Roi:
    """A rotated square crop: ``centre_px`` (2,), ``side_px``, ``rotation_deg`` (for
    :func:`pose2robot.vision.geometry.crop_transform`: counter-clockwise, turns the body upright)."""

    centre_px: np.ndarray
    side_px: float
    rotation_deg: float


def upright_rotation_deg(from_px: np.ndarray, to_px: np.ndarray) -> float:
    """The crop rotation that makes the image vector ``from -> to`` point up (-y) in the crop."""
    v = np.asarray(to_px, np.float64) - np.asarray(from_px, np.float64)
    return float(np.degrees(np.arctan2(v[1], v[0])) + 90.0) if np.hypot(*v) > 0 else 0.0


def roi_from_joints(joints_px: np.ndarray, scale: float = ROI_SCALE) -> Roi:
    """ROI from our 15 joints in image px (e.g. the finder's): centre mid-hips, mid-hips -> neck up, radius the
    farthest joint from the centre."""
    joints_px = np.asarray(joints_px, np.float64)
    centre = 0.5 * (joints_px[J.LEFT_HIP] + joints_px[J.RIGHT_HIP])
    r = float(np.max(np.linalg.norm(joints_px - centre, axis=-1)))
    return Roi(centre, max(2.0 * scale * r, 8.0), upright_rotation_deg(centre, joints_px[J.NECK]))


def roi_from_landmarks(landmarks_px: np.ndarray, scale: float = ROI_SCALE) -> Roi:
    """ROI of MediaPipe's tracking from the (39, 2) landmarks in image px: centre on landmark 33, radius and
    direction to landmark 34."""
    c, s = np.asarray(landmarks_px[ROI_CENTRE], np.float64), np.asarray(landmarks_px[ROI_SCALE_POINT], np.float64)
    return Roi(c, max(2.0 * scale * float(np.linalg.norm(s - c)), 8.0), upright_rotation_deg(c, s))


def rotate_world_to_camera(world_crop: np.ndarray, rotation_deg: float) -> np.ndarray:
    """(..., 3) world landmarks in the crop's axes (x right, y down, z away) -> the image/camera axes: the crop
    rotation undone about the camera axis."""
    t = np.radians(rotation_deg)
    rot = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])  # image -> crop (crop_transform)
    out = np.array(world_crop, np.float64, copy=True)
    out[..., :2] = out[..., :2] @ rot  # v_img = R^T v_crop, row vectors
    return out
