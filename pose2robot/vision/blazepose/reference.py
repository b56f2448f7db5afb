"""The LiteRT interpreter (``ai-edge-litert``, optional) as the reference for the imported network.

Used by the import check and the equivalence test only; never at run time.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.convert import load_blazepose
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
