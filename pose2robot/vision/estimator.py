"""PoseEstimator: any RGB image -> one person's 3D skeleton, with automatic person localisation.

Two passes of PoseNet, each by its own network when the weights file ships a finder (:mod:`.runtime`), else
both by the same one. Each network has its own input size ``S`` (the finder may run on a smaller one:
it only has to locate the person):

1. *Find*: the whole image letterboxed into the finder's ``S x S`` (aspect kept, grey bars). Gives a person
   probability ``p1`` and rough keypoints; ``p1 < min_person_score`` -> :class:`NoPersonDetected`.
2. *Refine*: a square crop (the refine network's ``S x S``) centred on the box of the rough keypoints, side
   ``crop_scale x`` its size (default: the weights file's ``crop_scale``, measured for its networks, else
   :data:`CROP_SCALE`; inside the refine training's crop range). Gives the
   returned 2D
   keypoints (mapped back to image pixels), root-relative 3D joints (camera axes) turned into the body
   frame, per-joint confidence and ``p2``. The person score is ``(p1 + p2) / 2`` and must also reach
   ``min_person_score``. With ``flip_test`` (off by default: measured +0.1 to +0.4 % PCK for ~+1.5 ms)
   the refine pass also runs on the mirrored crop (one batch of two) and the two answers are averaged
   (mirrored back: ``x -> 1 - x``, left/right swapped, 3D ``x -> -x``). ``refine_passes`` > 1 repeats
   step 2 on the previous pass's keypoints.
   With a caller's person ``box`` (``estimate(rgb, box=(x0, y0, x1, y1))``) step 1 is skipped and the
   crop is centred on that box (same ``crop_scale``); the person score is then ``p2``.
3. *Lift* (when the weights ship a lifter, :mod:`.lifter`): the 3D joints come from the refined 2D
   keypoints through the lifter instead of the CNN's 3D head.

Usage::

    with PoseEstimator() as est:
        result = est.estimate(rgb_uint8)      # or est.estimate_file("photo.jpg")
        result.to_json()
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.resources import asset_path
from pose2robot.twins.human.joints import MIRROR_INDEX as SWAP
from pose2robot.vision.backend import CROP_SCALE, WEIGHTS_FILE, _Lifecycle
from pose2robot.vision.backend_names import BACKENDS, DEFAULT_BACKEND, canonical_backend
from pose2robot.vision.geometry import (
    apply_affine,
    crop_transform,
    from_normalised,
    given_box,
    invert_affine,
    letterbox_transform,
    person_box,
    warp_downscale,
)
from pose2robot.vision.image_io import check_rgb
from pose2robot.vision.result import PoseEstimate
from pose2robot.vision.runtime import CropPrediction, LifterRunner, PoseNetRunner, read_weights
from pose2robot.vision.skeleton3d import camera_to_body

log = logging.getLogger(__name__)


class PoseEstimator(_Lifecycle):
    """Our PoseNet backend (module docstring). ``weights`` defaults to the shipped ``weights/posenet.pt``."""

    name = "ours"

    def __init__(
        self,
        weights: Path | str | None = None,
        threads: int = 1,
        min_person_score: float = 0.5,
        flip_test: bool = False,
        refine_passes: int = 1,
        crop_scale: float | None = None,
    ) -> None:
        self.weights = Path(weights) if weights is not None else asset_path("weights", WEIGHTS_FILE)
        state, where = read_weights(self.weights), str(self.weights)
        crop_scale = float(state.get("crop_scale", CROP_SCALE)) if crop_scale is None else crop_scale
        if refine_passes < 1 or crop_scale <= 1.0:
            raise ValueError(f"refine_passes >= 1 and crop_scale > 1 required, got {refine_passes}, {crop_scale}")
        self.min_person_score = min_person_score
        self.flip_test, self.refine_passes, self.crop_scale = flip_test, refine_passes, crop_scale
        self._runner = PoseNetRunner.from_state(state, where, threads=threads)
        self._finder = self._runner
        if "finder" in state:
            self._finder = PoseNetRunner.from_state(state["finder"], where, threads=threads)
        self._lifter = LifterRunner(state["lifter"], where) if "lifter" in state else None

    def close(self) -> None:
        self._runner.close()
        self._finder.close()

    def _pass(
        self, rgb: np.ndarray, affine: np.ndarray, flip: bool = False, find: bool = False
    ) -> tuple[CropPrediction, np.ndarray]:
        """One network pass (the finder's with ``find``) on the crop ``affine`` of ``rgb``: the prediction and
        its 2D in image px."""
        runner = self._finder if find else self._runner
        s = runner.input_size
        crop = warp_downscale(rgb, affine, s)
        if not flip:
            pred = runner.run(crop[None])
        else:
            both = runner.run(np.stack([crop, crop[:, ::-1]]))
            mirrored_coords = both.coords[1][SWAP] * [-1.0, 1.0] + [1.0, 0.0]
            pred = CropPrediction(
                0.5 * (both.coords[0] + mirrored_coords)[None],
                0.5 * (both.joints_3d[0] + both.joints_3d[1][SWAP] * [-1.0, 1.0, 1.0])[None],
                0.5 * (both.confidence[0] + both.confidence[1][SWAP])[None],
                both.person.mean(keepdims=True),
            )
        kp_px = apply_affine(invert_affine(affine), from_normalised(pred.coords[0], s))
        return pred, kp_px

    @property
    def has_lifter(self) -> bool:
        return self._lifter is not None

    def lift(self, keypoints_px: np.ndarray) -> np.ndarray:
        """(15, 2) keypoints (pixels) -> (15, 3) root-relative camera-axis joints by the shipped lifter."""
        if self._lifter is None:
            raise Pose2RobotError(f"{self.weights} ships no lifter")
        return self._lifter.run(keypoints_px)

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate:
        """(H, W, 3) uint8 RGB -> PoseEstimate; NoPersonDetected when the person score is too low.

        ``box``: the person's extent ``(x0, y0, x1, y1)`` in pixels when the caller knows it (a fixed
        teaching spot, an external detector): the find pass is skipped and the refine pass crops around
        the box; the person score is then the refine pass's alone.
        """
        check_rgb(rgb)
        rgb = np.ascontiguousarray(rgb)
        h, w = rgb.shape[:2]
        if box is None:
            pred1, kp1 = self._pass(rgb, letterbox_transform(h, w, self._finder.input_size), find=True)
            p1 = float(pred1.person[0])
            if p1 < self.min_person_score:
                raise NoPersonDetected(
                    f"no person found in the {w}x{h} image (person score {p1:.2f} < {self.min_person_score}); "
                    "use a photo showing one person, most of the body in view",
                    person_score=p1,
                    min_score=self.min_person_score,
                )
            located = person_box(kp1)  # all joints: measured to locate better than confident joints only
        else:
            located, p1 = given_box(box, h, w), None
        for k in range(self.refine_passes):
            affine = crop_transform(located.centre_px, self.crop_scale * located.size_px, self._runner.input_size)
            pred2, kp2 = self._pass(rgb, affine, self.flip_test and k == self.refine_passes - 1)
            located = person_box(kp2)
        p2 = float(pred2.person[0])
        score = p2 if p1 is None else 0.5 * (p1 + p2)
        if score < self.min_person_score:
            where = f"the {w}x{h} image" if box is None else f"the given box of the {w}x{h} image"
            raise NoPersonDetected(
                f"no person confirmed in {where} (person score {score:.2f} < {self.min_person_score}); "
                "use a photo showing one person, most of the body in view",
                person_score=score,
                min_score=self.min_person_score,
            )
        j3_cam = pred2.joints_3d[0] if self._lifter is None else self._lifter.run(kp2)
        try:
            j3_body = camera_to_body(j3_cam)
        except Pose2RobotError as exc:
            raise NoPersonDetected(f"the estimated skeleton is degenerate ({exc})") from None
        return PoseEstimate(j3_body, kp2, pred2.confidence[0], score, j3_cam, self.name)


#: The shipped BlazePose skeleton weights (weights/README.md).
BLAZEPOSE_WEIGHTS_FILE = "blazepose_skeleton.pt"


def make_estimator(
    backend: str = DEFAULT_BACKEND, weights: Path | str | None = None, threads: int = 1, engine: str | None = None
) -> _Lifecycle:
    """The estimator of ``backend`` (one of :data:`BACKENDS`, default BlazePose; ``ours``, deprecated, is
    ``posenet``). ``weights``: the backend's weights file (default the shipped one:
    ``weights/blazepose_skeleton.pt`` for "blazepose", ``weights/posenet.pt`` for "posenet"); ``engine``
    ("onnxruntime", the default, or "torch") is used by "blazepose" only. PoseNet's estimates keep
    ``backend == "ours"`` (the recorded name, for the verdict's thresholds and saved skeletons)."""
    if canonical_backend(backend) != backend:
        log.warning("backend %r is deprecated: use %r", backend, canonical_backend(backend))
    backend = canonical_backend(backend)
    if backend == "posenet":
        return PoseEstimator(weights, threads=threads)
    if backend == "mediapipe":
        from pose2robot.vision.mediapipe_backend import MediaPipeEstimator

        return MediaPipeEstimator()
    if backend == "blazepose":
        from pose2robot.vision.blazepose.estimator import BlazePoseEstimator
        from pose2robot.vision.blazepose.runtime import DEFAULT_ENGINE

        path = Path(weights) if weights is not None else asset_path("weights", BLAZEPOSE_WEIGHTS_FILE)
        return BlazePoseEstimator(path, threads=threads, engine=engine or DEFAULT_ENGINE)
    raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(map(repr, BACKENDS))}")
