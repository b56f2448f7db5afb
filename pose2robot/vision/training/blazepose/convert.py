"""Build time: the BlazePose tflite graph -> :class:`~pose2robot.vision.blazepose.network.BlazePoseGhum` weights.

Matching: the landmark/world/flag outputs depend on a chain of convolutions with residual shortcuts, so
their convolution ops, in the graph's (topological) order, are exactly the module's
:meth:`~.network.BlazePoseGhum.encoder_convs` in data-flow order; likewise the heatmap decoder's. Every
pair is checked (kind, filter shape, stride, padding, fused activation) before its weights are copied;
the equivalence test against the LiteRT interpreter checks the rest (adds, pads, pools, resizes).

The converted file (``torch.save``): ``{"model": state dict, "model_config": {"heatmaps": bool},
"source": {"file", "sha256", "licence"}}``, float32 (the graph's float16 weights, exactly). Run time reads it
with :func:`pose2robot.vision.blazepose.weights.load_blazepose`.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.layers import TfConv2d, conv_weight_from_tflite, depthwise_weight_from_tflite
from pose2robot.vision.blazepose.network import BlazePoseGhum
from pose2robot.vision.training.blazepose.tflite_graph import TfliteGraph, TfliteOp, read_tflite
from pose2robot.vision.weights_io import save_weights

LANDMARK_OUTPUTS = ["Identity", "Identity_4", "Identity_1"]
HEATMAP_OUTPUT = "Identity_3"
LICENCE = "Apache-2.0 (MediaPipe models; google-ai-edge/mediapipe-samples issue 407)"
_ACT = {0: None, 1: "relu", 3: "relu6"}
_CONV_KINDS = ("CONV_2D", "DEPTHWISE_CONV_2D")


def _check(op: TfliteOp, layer: TfConv2d, graph: TfliteGraph, where: str) -> tuple[np.ndarray, np.ndarray]:
    want = "DEPTHWISE_CONV_2D" if layer.depthwise else "CONV_2D"
    assert layer.bias is not None  # TfConv2d always has one
    w = graph.constant(op.inputs[1])
    b = graph.constant(op.inputs[2])
    weight = depthwise_weight_from_tflite(w) if layer.depthwise else conv_weight_from_tflite(w)
    act = _ACT.get(op.options["act"], f"unsupported activation {op.options['act']}")
    problems = []
    if op.kind != want:
        problems.append(f"kind {op.kind} != {want}")
    if weight.shape != tuple(layer.weight.shape) or b.shape != tuple(layer.bias.shape):
        problems.append(f"filter {weight.shape} != {tuple(layer.weight.shape)}")
    if op.options["stride"] != tuple(layer.stride) or op.options["dilation"] != (1, 1):
        problems.append(f"stride {op.options['stride']} != {tuple(layer.stride)}")
    if op.kind == "DEPTHWISE_CONV_2D" and op.options["multiplier"] != 1:
        problems.append(f"depth multiplier {op.options['multiplier']}")
    # "explicit": a PAD op before a VALID conv; a 1x1 "same" conv is also "valid" in the graph
    pad_ok = op.options["padding"] == layer.tf_padding or (
        layer.tf_padding == "explicit" and op.options["padding"] == "valid") or layer.kernel_size == (1, 1)  # fmt: skip
    if not pad_ok:
        problems.append(f"padding {op.options['padding']} != {layer.tf_padding}")
    if act != layer.act:
        problems.append(f"activation {act} != {layer.act}")
    if problems:
        raise Pose2RobotError(f"{where}: graph op {op.index} does not match the module: {'; '.join(problems)}")
    return weight, b


def load_from_graph(model: BlazePoseGhum, graph: TfliteGraph) -> BlazePoseGhum:
    """Copy the graph's weights into ``model`` (Pose2RobotError on any structural mismatch)."""
    branches: list[tuple[str, list[TfConv2d], list[TfliteOp]]] = []
    main_ops = [op for op in graph.ancestors(LANDMARK_OUTPUTS) if op.kind in _CONV_KINDS]
    branches.append(("landmark path", model.encoder_convs(), main_ops))
    if model.decoder is not None:
        main = {op.index for op in main_ops}
        heat_ops = [op for op in graph.ancestors([HEATMAP_OUTPUT]) if op.kind in _CONV_KINDS and op.index not in main]
        branches.append(("heatmap decoder", model.decoder.convs(), heat_ops))
    for where, layers, ops in branches:
        if len(layers) != len(ops):
            raise Pose2RobotError(f"{where}: the graph has {len(ops)} convolutions, the module {len(layers)}")
        with torch.no_grad():
            for layer, op in zip(layers, ops, strict=True):
                weight, bias = _check(op, layer, graph, where)
                layer.weight.copy_(torch.from_numpy(weight))
                layer.bias.copy_(torch.from_numpy(bias))  # type: ignore[union-attr]
    return model


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def import_blazepose(tflite_path: Path | str, out: Path | str | None = None, heatmaps: bool = False) -> dict[str, Any]:
    """Read ``pose_landmark_full.tflite``, build the module with its weights, and write the converted file to
    ``out`` when given; returns the saved dict."""
    tflite_path = Path(tflite_path)
    model = load_from_graph(BlazePoseGhum(heatmaps=heatmaps), read_tflite(tflite_path))
    state = {
        "model": {k: v.detach().clone() for k, v in model.state_dict().items()},
        "model_config": {"heatmaps": heatmaps},
        "source": {"file": tflite_path.name, "sha256": _sha256(tflite_path), "licence": LICENCE},
    }
    if out is not None:
        save_weights(state, out)
    return state
