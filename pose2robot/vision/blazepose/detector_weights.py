"""The shipped pose detector weights (``weights/blazepose_detector.pt``) -> the detector network.

The file is written at build time by :mod:`pose2robot.vision.training.blazepose.detector_convert` (see there
for its layout): each tensor as its non-zero float16 values and a packed bit mask of where they go; it is
loaded here as float32.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.detector_net import BlazePoseDetectorNet
from pose2robot.vision.weights_io import read_weights

KIND = "blazepose_detector"
DETECTOR_FILE = "blazepose_detector.pt"


def unpack_tensor(packed: dict[str, Any]) -> torch.Tensor:
    """The float32 tensor of a packed ``{"shape", "mask", "values"}`` dict (ValueError when its parts disagree)."""
    shape = [int(d) for d in packed["shape"]]
    n = int(np.prod(shape))
    nz = np.unpackbits(packed["mask"].numpy(), count=n).astype(bool)
    values = packed["values"].numpy()
    if int(nz.sum()) != values.size:
        raise ValueError(f"mask has {int(nz.sum())} non-zeros, values {values.size}")
    out = np.zeros(n, np.float32)
    out[nz] = values.astype(np.float32)
    return torch.from_numpy(out.reshape(shape))


def detector_from_state(state: dict[str, Any], where: str = "weights") -> BlazePoseDetectorNet:
    """The module (eval mode, float32) from a detector weights dict."""
    try:
        if state["model_config"]["kind"] != KIND:
            raise KeyError(f"model_config kind {state['model_config']['kind']!r} is not {KIND!r}")
        model = BlazePoseDetectorNet()
        model.load_state_dict({k: unpack_tensor(v) for k, v in state["model"].items()})
    except (KeyError, RuntimeError, TypeError, AttributeError, ValueError) as exc:
        raise Pose2RobotError(f"cannot load the pose detector weights from {where}: {exc}") from None
    return model.eval()


def load_detector(path: Path | str) -> BlazePoseDetectorNet:
    """The detector from its weights file (Pose2RobotError when missing or unreadable)."""
    return detector_from_state(read_weights(path, "the pose detector weights", weights_only=True), str(path))
