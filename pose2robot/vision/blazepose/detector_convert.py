"""``pose_detection.tflite`` -> :class:`~.detector_net.BlazePoseDetectorNet` weights, and the shipped file.

Build time: the graph is read with :func:`.tflite_graph.read_tflite` (its filters are stored sparse, CSR
over the input channels, and densified there). Its 73 convolutions, in the graph's order, are the
module's :meth:`~.detector_net.BlazePoseDetectorNet.graph_order_convs`; every pair is checked (kind,
filter shape, stride, padding, fused activation) before the weights are copied, as for the landmark
network (:mod:`.convert`); the equivalence test against LiteRT checks the rest.

The shipped file (``weights/blazepose_detector.pt``, ``torch.save``, ~2.3 MB): ``{"model": {name:
{"shape", "mask", "values"}}, "model_config": {"kind": "blazepose_detector", "input_size": 224},
"source": {"file", "sha256", "licence"}}``: each tensor as its non-zero float16 values in row-major order
and a bit mask of where they go (``numpy.packbits``; 69 % of the graph's weights are zero). The float16
values are the graph's own float16 weights, so nothing is lost; it is loaded as float32. Run time reads
only this file, never the wheel.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.convert import LICENCE, _check, _sha256
from pose2robot.vision.blazepose.detector_net import DETECTOR_INPUT_SIZE, BlazePoseDetectorNet
from pose2robot.vision.blazepose.tflite_graph import TfliteGraph, read_tflite
from pose2robot.vision.weights_io import save_weights

KIND = "blazepose_detector"
DETECTOR_FILE = "blazepose_detector.pt"
_CONV_KINDS = ("CONV_2D", "DEPTHWISE_CONV_2D")


def detector_from_graph(graph: TfliteGraph) -> BlazePoseDetectorNet:
    """The module with the graph's weights (Pose2RobotError on any structural mismatch)."""
    model = BlazePoseDetectorNet()
    layers = model.graph_order_convs()
    ops = [op for op in graph.ops if op.kind in _CONV_KINDS]
    if len(layers) != len(ops):
        raise Pose2RobotError(f"pose detector: the graph has {len(ops)} convolutions, the module {len(layers)}")
    with torch.no_grad():
        for layer, op in zip(layers, ops, strict=True):
            weight, bias = _check(op, layer, graph, "pose detector")
            layer.weight.copy_(torch.from_numpy(weight))
            layer.bias.copy_(torch.from_numpy(bias))  # type: ignore[union-attr]
    return model.eval()


def pack_tensor(t: torch.Tensor) -> dict[str, Any]:
    """A tensor as ``{"shape", "mask" (packed bits, uint8), "values" (float16 non-zeros)}``."""
    a = t.detach().cpu().half().numpy().ravel()
    nz = a != 0
    return {"shape": list(t.shape), "mask": torch.from_numpy(np.packbits(nz)),
            "values": torch.from_numpy(a[nz].copy())}  # fmt: skip


def unpack_tensor(packed: dict[str, Any]) -> torch.Tensor:
    """The float32 tensor of :func:`pack_tensor`'s dict (ValueError when its parts disagree)."""
    shape = [int(d) for d in packed["shape"]]
    n = int(np.prod(shape))
    nz = np.unpackbits(packed["mask"].numpy(), count=n).astype(bool)
    values = packed["values"].numpy()
    if int(nz.sum()) != values.size:
        raise ValueError(f"mask has {int(nz.sum())} non-zeros, values {values.size}")
    out = np.zeros(n, np.float32)
    out[nz] = values.astype(np.float32)
    return torch.from_numpy(out.reshape(shape))


def import_detector(tflite_path: Path | str, out: Path | str | None = None) -> dict[str, Any]:
    """Read ``pose_detection.tflite``; write the shippable float16 file to ``out`` when given; return it."""
    tflite_path = Path(tflite_path)
    model = detector_from_graph(read_tflite(tflite_path))
    state = {
        "model": {k: pack_tensor(v) for k, v in model.state_dict().items()},
        "model_config": {"kind": KIND, "input_size": DETECTOR_INPUT_SIZE},
        "source": {"file": tflite_path.name, "sha256": _sha256(tflite_path), "licence": LICENCE},
    }
    if out is not None:
        save_weights(state, out)
    return state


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
    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except (OSError, RuntimeError, EOFError, ValueError, pickle.UnpicklingError) as exc:
        raise Pose2RobotError(f"cannot load the pose detector weights from {path}: {exc}") from None
    return detector_from_state(state, str(path))
