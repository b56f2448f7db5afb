"""BlazePoseEstimator: RGB image -> one person's 15-joint skeleton through the BlazePose-based network.

1. *Locate*: our PoseNet finder (the ``finder`` part of ``weights/posenet.pt``) on the letterboxed image
   (or, with a caller's ``box``, on the square of ``box_scale`` x the box) gives rough joints and a person
   score ``p1`` (< ``min_person_score`` -> :class:`NoPersonDetected`); the crop is MediaPipe's ROI of those
   joints (:func:`.landmarks.roi_from_joints`, ``roi_scale``: centred on the hips, body upright).
2. *Skeleton*: :class:`~.heads.BlazePoseSkeleton` on the crop -> our 15 joints (2D, 3D in the crop's axes),
   confidences and ``p2``.
3. ``passes`` = 2: a second crop, the ROI of the first pass's joints (``track_scale``), and step 2 again.

The 3D joints are turned from the crop's axes to the camera's, rescaled to the nominal stature and turned
into the body frame. The person score is ``(p1 + p2) / 2``. Hands: the last pass's hand landmarks, where
visible, become the skeleton's optional hand points the same way (:mod:`.hands`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.resources import asset_path
from pose2robot.vision.backend import WEIGHTS_FILE, _Lifecycle
from pose2robot.vision.blazepose.hands import hands_in_body_frame
from pose2robot.vision.blazepose.heads import BlazePoseSkeleton
from pose2robot.vision.blazepose.landmarks import Roi, roi_from_joints, rotate_world_to_camera, to_ours
from pose2robot.vision.blazepose.runtime import LandmarkCropPrediction, SkeletonRunner
from pose2robot.vision.blazepose.weights import load_skeleton
from pose2robot.vision.geometry import (
    apply_affine,
    crop_transform,
    from_normalised,
    given_box,
    invert_affine,
    letterbox_transform,
    warp_downscale,
)
from pose2robot.vision.image_io import check_rgb
from pose2robot.vision.result import PoseEstimate
from pose2robot.vision.runtime import CropPrediction, PoseNetRunner, posenet_from_state, read_weights
from pose2robot.vision.skeleton3d import NOMINAL_STATURE_CHAIN_M, camera_to_body, normalise_root_relative, stature_chain

#: Crop side / (2 x radius) from the finder's joints: rougher than MediaPipe's detector, so a larger crop
#: than MediaPipe's 1.25 (measured, docs/vision.md); the second pass's; crop / box with a given box.
FIND_SCALE = 1.75
TRACK_SCALE = 1.5
BOX_SCALE = 1.5


class BlazePoseEstimator(_Lifecycle):
    """The estimator of the module docstring. ``weights``: a BlazePose weights file (:mod:`.weights`, any
    kind) or a ``(model, input_size)`` pair; ``finder_weights``: a PoseNet file with a ``finder`` part
    (default the shipped ``weights/posenet.pt``)."""

    name = "blazepose"

    def __init__(
        self,
        weights: Path | str | tuple[BlazePoseSkeleton, int],
        finder_weights: Path | str | None = None,
        threads: int = 1,
        passes: int = 1,
        roi_scale: float = FIND_SCALE,
        track_scale: float = TRACK_SCALE,
        box_scale: float = BOX_SCALE,
        min_person_score: float = 0.5,
        engine: str = "torch",
        channels_last: bool = True,
        freeze: bool = True,
    ) -> None:
        if passes not in (1, 2) or min(roi_scale, track_scale, box_scale) <= 0.5:
            raise ValueError(f"passes in (1, 2) and scales > 0.5 required, got {passes}, "
                             f"{roi_scale}, {track_scale}, {box_scale}")  # fmt: skip
        self.passes, self.roi_scale, self.track_scale, self.box_scale = passes, roi_scale, track_scale, box_scale
        self.min_person_score = min_person_score
        model, size = load_skeleton(weights) if isinstance(weights, (str, Path)) else weights
        self._net = SkeletonRunner(model, size, threads, engine, channels_last, freeze, landmarks=True)
        finder_path = Path(finder_weights) if finder_weights is not None else asset_path("weights", WEIGHTS_FILE)
        state = read_weights(finder_path)
        self._finder = PoseNetRunner(posenet_from_state(state.get("finder", state), str(finder_path)), threads)

    def close(self) -> None:
        self._net.close()
        self._finder.close()

    def locate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> tuple[Roi, float]:
        """The finder's ROI and person score (NoPersonDetected below ``min_person_score``)."""
        h, w = rgb.shape[:2]
        s = self._finder.input_size
        if box is None:
            affine = letterbox_transform(h, w, s)
        else:
            b = given_box(box, h, w)
            affine = crop_transform(b.centre_px, self.box_scale * b.size_px, s)
        pred = self._finder.run(warp_downscale(rgb, affine, s)[None])
        p1 = float(pred.person[0])
        if p1 < self.min_person_score:
            where = f"the {w}x{h} image" if box is None else f"the given box of the {w}x{h} image"
            raise NoPersonDetected(
                f"no person found in {where} (person score {p1:.2f} < {self.min_person_score}); "
                "use a photo showing one person, most of the body in view"
            )
        kp = apply_affine(invert_affine(affine), from_normalised(pred.coords[0], s))
        return roi_from_joints(kp, self.roi_scale), p1

    def skeleton(self, rgb: np.ndarray, roi: Roi) -> tuple[CropPrediction, np.ndarray]:
        """One pass on ``roi``: the crop prediction (3D turned to camera axes) and its 2D in image px."""
        s = self._net.input_size
        affine = crop_transform(roi.centre_px, roi.side_px, s, roi.rotation_deg)
        pred = self._net.run(warp_downscale(rgb, affine, s)[None])
        px = apply_affine(invert_affine(affine), from_normalised(pred.coords[0], s))
        j3 = rotate_world_to_camera(pred.joints_3d, roi.rotation_deg)
        if isinstance(pred, LandmarkCropPrediction):  # the hands' world landmarks turned like the joints
            world = rotate_world_to_camera(pred.world_landmarks, roi.rotation_deg)
            return LandmarkCropPrediction(pred.coords, j3, pred.confidence, pred.person, pred.landmarks, world), px
        return CropPrediction(pred.coords, j3, pred.confidence, pred.person), px

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate:
        """As :meth:`pose2robot.vision.estimator.PoseEstimator.estimate`."""
        check_rgb(rgb)
        rgb = np.ascontiguousarray(rgb)
        h, w = rgb.shape[:2]
        roi, p1 = self.locate(rgb, box)
        for k in range(self.passes):
            pred, px = self.skeleton(rgb, roi)
            if k + 1 < self.passes:
                roi = roi_from_joints(px, self.track_scale)
        score = 0.5 * (p1 + float(pred.person[0]))
        if score < self.min_person_score:
            where = f"the {w}x{h} image" if box is None else f"the given box of the {w}x{h} image"
            raise NoPersonDetected(
                f"no person confirmed in {where} (person score {score:.2f} < {self.min_person_score}); "
                "use a photo showing one person, most of the body in view"
            )
        j3_cam = normalise_root_relative(pred.joints_3d[0])
        try:
            j3_body = camera_to_body(j3_cam)
        except Pose2RobotError as exc:
            raise NoPersonDetected(f"the estimated skeleton is degenerate ({exc})") from None
        hands = {}
        if isinstance(pred, LandmarkCropPrediction):
            world = pred.world_landmarks[0]  # scaled like the joints: the landmarks' own stature chain
            scale = NOMINAL_STATURE_CHAIN_M / max(float(stature_chain(to_ours(world))), 1e-6)
            hands = hands_in_body_frame(world, pred.landmarks[0, :, 3], j3_cam, j3_body, scale)
        return PoseEstimate(j3_body, px, pred.confidence[0], score, j3_cam, self.name, hands)
