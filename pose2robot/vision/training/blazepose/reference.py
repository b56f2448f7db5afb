"""The LiteRT interpreter (``ai-edge-litert``, optional) as the reference for the imported network.

Used by the import check and the equivalence test only; never at run time.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.weights import load_blazepose
from pose2robot.vision.image_io import read_image

INPUT_SIZE = 256


def litert_outputs(tflite: Path | str, x_nhwc: np.ndarray, threads: int = 1) -> dict[str, np.ndarray]:
    """Run the tflite graph on (1, 256, 256, 3) float32 RGB in [0, 1]: output name -> array."""
    try:
        from ai_edge_litert.interpreter import Interpreter
    except ImportError:
        raise Pose2RobotError("the LiteRT reference needs: pip install 'ai-edge-litert==2.3.0'") from None
    it = Interpreter(model_path=str(tflite), num_threads=threads)
    it.allocate_tensors()
    it.set_tensor(it.get_input_details()[0]["index"], np.ascontiguousarray(x_nhwc, np.float32))
    it.invoke()
    return {d["name"]: it.get_tensor(d["index"]).copy() for d in it.get_output_details()}


def photo_input(image: Path | str) -> np.ndarray:
    """A photo resized to the network's (1, 256, 256, 3) float32 input in [0, 1]."""
    rgb = read_image(image)
    return (cv2.resize(rgb, (INPUT_SIZE, INPUT_SIZE), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0)[None]


def compare_with_litert(weights: Path | str, tflite: Path | str, image: Path | str) -> dict[str, float]:
    """Max abs differences torch vs LiteRT on ``image``: landmark x/y (px), all 195 landmark values, world
    landmarks (m), pose flag, and heatmaps when the weights carry the decoder."""
    x = photo_input(image)
    ref = litert_outputs(tflite, x)
    model = load_blazepose(weights)
    with torch.inference_mode():
        out = model(torch.from_numpy(x).permute(0, 3, 1, 2))
    lm, ref_lm = out.landmarks.numpy()[0], ref["Identity"].reshape(39, 5)
    diff = {
        "landmarks_xy_px": float(np.abs(lm[:, :2] - ref_lm[:, :2]).max()),
        "landmarks_all": float(np.abs(lm - ref_lm).max()),
        "world_m": float(np.abs(out.world.numpy()[0] - ref["Identity_4"].reshape(39, 3)).max()),
        "flag": float(abs(torch.sigmoid(out.flag_logit).item() - float(ref["Identity_1"].ravel()[0]))),
    }
    if out.heatmaps is not None:
        diff["heatmaps"] = float(np.abs(out.heatmaps.numpy()[0].transpose(1, 2, 0) - ref["Identity_3"][0]).max())
    return diff


def detector_litert_outputs(tflite: Path | str, x_nhwc: np.ndarray, threads: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The pose detector graph on (1, 224, 224, 3) float32 RGB in [-1, 1]: score logits (2254,), regression
    (2254, 12)."""
    out = litert_outputs(tflite, x_nhwc, threads)
    return out["Identity_1"].reshape(-1), out["Identity"].reshape(-1, 12)


def detector_input(rgb: np.ndarray) -> np.ndarray:
    """An image letterboxed (black border) into the detector's (1, 224, 224, 3) float32 input in [-1, 1], as
    :class:`~pose2robot.vision.blazepose.detector.PersonDetector` makes it."""
    from pose2robot.vision.geometry import letterbox_transform, warp_downscale

    h, w = rgb.shape[:2]
    x = warp_downscale(rgb, letterbox_transform(h, w, 224), 224, pad_value=0)
    return (x.astype(np.float32) / np.float32(127.5) - np.float32(1.0))[None]


def compare_detector_with_litert(weights: Path | str, tflite: Path | str, image: Path | str) -> dict[str, float]:
    """Max abs differences torch (the shipped float16 file) vs LiteRT on ``image``: score logits, box and
    keypoint regressions (input px), and the decoded top detection's keypoints (input px)."""
    from pose2robot.vision.blazepose.detection import decode, ssd_anchors, weighted_nms
    from pose2robot.vision.blazepose.detector_weights import load_detector

    x = detector_input(read_image(image))
    ref_logits, ref_reg = detector_litert_outputs(tflite, x)
    with torch.inference_mode():
        out = load_detector(weights)(torch.from_numpy(x).permute(0, 3, 1, 2))
    logits, reg = out.score_logits.numpy()[0], out.regression.numpy()[0]
    anchors = ssd_anchors()
    ours, ref = weighted_nms(decode(logits, reg, anchors)), weighted_nms(decode(ref_logits, ref_reg, anchors))
    diff = {
        "score_logits": float(np.abs(logits - ref_logits).max()),
        "regression_px": float(np.abs(reg - ref_reg).max()),
        "detections": float(len(ours)),
        "reference_detections": float(len(ref)),
    }
    if len(ours) and len(ref):
        diff["top_keypoints_px"] = float(224 * np.abs(ours.keypoints[0] - ref.keypoints[0]).max())
        diff["top_score"] = float(abs(ours.scores[0] - ref.scores[0]))
    return diff
