"""MediaPipe Pose as a peer backend behind the estimator interface (optional extra ``[mediapipe]``).

``mediapipe==0.10.14`` bundles its full landmark model, so ``model_complexity=1`` runs offline (0 and 2
would download). Its 33 landmarks map to our 15 joints as: shoulders, elbows, wrists, hips, knees, ankles
directly (the person's own left/right, as ours); ``pelvis`` = mid-hips; ``neck`` = mid-shoulders;
``head`` (top of head, which MediaPipe lacks) = ``e + HEAD_TOP_FROM_EARS (e - n)`` with ``e`` the mid-ears
and ``n`` our neck: an approximation, so head PCK of this backend is expected to be poorer.

World landmarks (metres, origin between the hips, x right / y down / z away from the camera, i.e. camera
axes) are rescaled to the nominal stature like ours and turned into the body frame. ``confidence`` is
MediaPipe's landmark visibility; ``person_score`` is 1.0 when its detector found a person (it has no score).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.backend import CROP_SCALE, _Lifecycle
from pose2robot.vision.geometry import given_box
from pose2robot.vision.image_io import check_rgb
from pose2robot.vision.result import PoseEstimate
from pose2robot.vision.skeleton3d import camera_to_body, normalise_root_relative

HEAD_TOP_FROM_EARS = 0.6
#: MediaPipe landmark index of each directly mapped joint.
MP_INDEX = {
    J.LEFT_SHOULDER: 11, J.RIGHT_SHOULDER: 12, J.LEFT_ELBOW: 13, J.RIGHT_ELBOW: 14,
    J.LEFT_WRIST: 15, J.RIGHT_WRIST: 16, J.LEFT_HIP: 23, J.RIGHT_HIP: 24,
    J.LEFT_KNEE: 25, J.RIGHT_KNEE: 26, J.LEFT_ANKLE: 27, J.RIGHT_ANKLE: 28,
}  # fmt: skip
LEFT_EAR, RIGHT_EAR = 7, 8


def landmarks_to_ours(points: np.ndarray) -> np.ndarray:
    """(33, D) MediaPipe landmarks (or visibilities, D = 1) -> (15, D) in HumanJoint order."""
    out = np.zeros((15, points.shape[1]), dtype=float)
    for joint, idx in MP_INDEX.items():
        out[joint] = points[idx]
    out[J.PELVIS] = 0.5 * (points[23] + points[24])
    out[J.NECK] = 0.5 * (points[11] + points[12])
    ears = 0.5 * (points[LEFT_EAR] + points[RIGHT_EAR])
    out[J.HEAD] = ears + HEAD_TOP_FROM_EARS * (ears - out[J.NECK])
    return out


class MediaPipeEstimator(_Lifecycle):
    """``with MediaPipeEstimator() as est: est.estimate(rgb)``; needs ``pip install mediapipe==0.10.14``."""

    name = "mediapipe"

    def __init__(self) -> None:
        try:
            import mediapipe as mp
        except ImportError:
            raise Pose2RobotError(
                "the MediaPipe backend needs the optional extra: pip install 'pose2robot[mediapipe]' "
                "(mediapipe==0.10.14)"
            ) from None
        self._pose = mp.solutions.pose.Pose(static_image_mode=True, model_complexity=1)

    def close(self) -> None:
        if self._pose is not None:
            self._pose.close()
            self._pose = None

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate:
        """As :meth:`PoseEstimator.estimate`; with ``box`` MediaPipe runs on the image cut to the square of
        :data:`CROP_SCALE` (1.5) x the box around its centre, clipped to the image (its own detector then
        frames the person inside)."""
        check_rgb(rgb)
        if self._pose is None:
            raise Pose2RobotError("MediaPipeEstimator is closed")
        h, w = rgb.shape[:2]
        x0 = y0 = 0
        view = rgb
        if box is not None:
            b = given_box(box, h, w)
            half = 0.5 * CROP_SCALE * b.size_px
            x0, y0 = (max(0, int(np.floor(c - half))) for c in b.centre_px)
            x1, y1 = min(w, int(np.ceil(b.centre_px[0] + half))), min(h, int(np.ceil(b.centre_px[1] + half)))
            view = rgb[y0:y1, x0:x1]
        res = self._pose.process(np.ascontiguousarray(view))
        if res.pose_landmarks is None or res.pose_world_landmarks is None:
            where = f"the {w}x{h} image" if box is None else f"the given box of the {w}x{h} image"
            raise NoPersonDetected(f"MediaPipe found no person in {where}")
        vh, vw = view.shape[:2]
        lm = np.array([[p.x * vw - 0.5 + x0, p.y * vh - 0.5 + y0, p.visibility] for p in res.pose_landmarks.landmark])
        world = np.array([[p.x, p.y, p.z] for p in res.pose_world_landmarks.landmark])
        kp = landmarks_to_ours(lm[:, :2])
        vis = landmarks_to_ours(lm[:, 2:3])[:, 0]
        vis[J.PELVIS] = min(lm[23, 2], lm[24, 2])
        j3_cam = normalise_root_relative(landmarks_to_ours(world))
        try:
            j3_body = camera_to_body(j3_cam)
        except Pose2RobotError as exc:
            raise NoPersonDetected(f"MediaPipe's skeleton is degenerate ({exc})") from None
        return PoseEstimate(j3_body, kp, np.clip(vis, 0.0, 1.0), 1.0, j3_cam, self.name)
