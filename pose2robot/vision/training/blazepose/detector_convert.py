"""Build time: ``pose_detection.tflite`` -> :class:`~pose2robot.vision.blazepose.detector_net.BlazePoseDetectorNet`
weights, and the shipped file.

The graph is read with :func:`.tflite_graph.read_tflite` (its filters are stored sparse, CSR
over the input channels, and densified there). Its 73 convolutions, in the graph's order, are the
module's ``graph_order_convs()``; every pair is checked (kind, filter shape, stride, padding, fused
activation) before the weights are copied, as for the landmark network (:mod:`.convert`); the equivalence
test against LiteRT checks the rest.

The shipped file (``weights/blazepose_detector.pt``, ``torch.save``, ~2.3 MB): ``{"model": {name:
{"shape", "mask", "values"}}, "model_config": {"kind": "blazepose_detector", "input_size": 224},
"source": {"file", "sha256", "licence"}}``: each tensor as its non-zero float16 values in row-major order
and a bit mask of where they go (``numpy.packbits``; 69 % of the graph's weights are zero). The float16
values are the graph's own float16 weights, so nothing is lost; it is loaded as float32. Run time reads
only this file (:mod:`pose2robot.vision.blazepose.detector_weights`), never the wheel.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.detector_net import DETECTOR_INPUT_SIZE, BlazePoseDetectorNet
from pose2robot.vision.blazepose.detector_weights import KIND
from pose2robot.vision.training.blazepose.convert import LICENCE, _check, _sha256
from pose2robot.vision.training.blazepose.tflite_graph import TfliteGraph, read_tflite
from pose2robot.vision.weights_io import save_weights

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
