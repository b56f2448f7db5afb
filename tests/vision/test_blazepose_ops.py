"""TFLite op semantics of the BlazePose layers against hand-written numpy references (no wheel needed),
and the converter on a synthetic graph built from a module's own weights in TFLite layouts."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.blazepose.layers import (
    TfConv2d,
    conv_weight_from_tflite,
    depthwise_weight_from_tflite,
    tf_max_pool_2x2,
    tf_resize_bilinear_x2,
    tf_same_padding,
)
from pose2robot.vision.blazepose.network import SUPPORTED_INPUT_SIZES, BlazePoseGhum
from pose2robot.vision.training.blazepose.convert import LANDMARK_OUTPUTS, load_from_graph
from pose2robot.vision.training.blazepose.tflite_graph import TfliteGraph, TfliteOp


@pytest.mark.parametrize(
    ("n", "k", "s", "expected"),
    [(8, 3, 2, (0, 1)), (7, 3, 2, (1, 1)), (3, 3, 2, (1, 1)), (16, 5, 2, (1, 2)), (5, 5, 1, (2, 2)), (4, 1, 1, (0, 0))],
)
def test_tf_same_padding_by_hand(n: int, k: int, s: int, expected: tuple[int, int]) -> None:
    # total = max((ceil(n/s) - 1) s + k - n, 0); e.g. n=16, k=5, s=2: 7*2 + 5 - 16 = 3 -> (1, 2)
    assert tf_same_padding(n, k, s) == expected


def _np_conv_nhwc(x: np.ndarray, w_ohwi: np.ndarray, b: np.ndarray, stride: int, pads: tuple[int, int]) -> np.ndarray:
    """TF conv reference: NHWC input, OHWI filter, (before, after) zero padding on both spatial axes."""
    xp = np.pad(x, ((0, 0), pads, pads, (0, 0)))
    o, kh, kw, _ = w_ohwi.shape
    oh = (xp.shape[1] - kh) // stride + 1
    ow = (xp.shape[2] - kw) // stride + 1
    out = np.zeros((x.shape[0], oh, ow, o))
    for i in range(oh):
        for j in range(ow):
            patch = xp[:, i * stride : i * stride + kh, j * stride : j * stride + kw, :]
            out[:, i, j, :] = np.einsum("nhwc,ohwc->no", patch, w_ohwi) + b
    return out


def _np_depthwise_nhwc(
    x: np.ndarray, w_1hwc: np.ndarray, b: np.ndarray, stride: int, pads: tuple[int, int]
) -> np.ndarray:
    xp = np.pad(x, ((0, 0), pads, pads, (0, 0)))
    _, kh, kw, c = w_1hwc.shape
    oh = (xp.shape[1] - kh) // stride + 1
    ow = (xp.shape[2] - kw) // stride + 1
    out = np.zeros((x.shape[0], oh, ow, c))
    for i in range(oh):
        for j in range(ow):
            patch = xp[:, i * stride : i * stride + kh, j * stride : j * stride + kw, :]
            out[:, i, j, :] = np.einsum("nhwc,hwc->nc", patch, w_1hwc[0]) + b
    return out


def _run(layer: TfConv2d, x_nhwc: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        y = layer(torch.from_numpy(x_nhwc.transpose(0, 3, 1, 2)).float())
    return y.numpy().transpose(0, 2, 3, 1)


@pytest.mark.parametrize(("n", "k", "s"), [(8, 3, 2), (7, 3, 2), (9, 5, 2), (6, 3, 1), (6, 5, 1)])
def test_conv_same_and_ohwi_layout(n: int, k: int, s: int) -> None:
    rng = np.random.default_rng(n * 10 + k)
    x = rng.normal(size=(2, n, n, 3))
    w = rng.normal(size=(4, k, k, 3))  # OHWI
    b = rng.normal(size=4)
    layer = TfConv2d(3, 4, k, s, "same")
    with torch.no_grad():
        layer.weight.copy_(torch.from_numpy(conv_weight_from_tflite(w)))
        layer.bias.copy_(torch.from_numpy(b))
    ref = _np_conv_nhwc(x, w, b, s, tf_same_padding(n, k, s))
    assert _run(layer, x).shape == (2, math.ceil(n / s), math.ceil(n / s), 4)
    np.testing.assert_allclose(_run(layer, x), ref, atol=1e-4)


@pytest.mark.parametrize(("n", "k", "s", "padding"), [(8, 3, 2, "same"), (8, 3, 1, "same"), (8, 5, 2, "explicit")])
def test_depthwise_1hwo_layout_relu6(n: int, k: int, s: int, padding: str) -> None:
    rng = np.random.default_rng(k * 7 + s)
    x = rng.normal(size=(1, n, n, 5)) * 4
    w = rng.normal(size=(1, k, k, 5))  # 1HWO
    b = rng.normal(size=5)
    layer = TfConv2d(5, 5, k, s, padding, act="relu6", depthwise=True)
    with torch.no_grad():
        layer.weight.copy_(torch.from_numpy(depthwise_weight_from_tflite(w)))
        layer.bias.copy_(torch.from_numpy(b))
    pads = tf_same_padding(n, k, s) if padding == "same" else ((k - 1) // 2, (k - 1) // 2)
    ref = np.clip(_np_depthwise_nhwc(x, w, b, s, pads), 0.0, 6.0)
    np.testing.assert_allclose(_run(layer, x), ref, atol=1e-4)
    assert (ref == 6.0).any() and (ref == 0.0).any()  # both clamps exercised


def _tflite_resize_bilinear(x: np.ndarray, oh: int, ow: int) -> np.ndarray:
    """TFLite reference kernel, half_pixel_centers=True, align_corners=False, NHWC."""
    _, h, w, _ = x.shape
    out = np.zeros((x.shape[0], oh, ow, x.shape[3]))
    for y in range(oh):
        iy = (y + 0.5) * (h / oh) - 0.5
        y0, y1 = max(int(math.floor(iy)), 0), min(int(math.ceil(iy)), h - 1)
        for xx in range(ow):
            ix = (xx + 0.5) * (w / ow) - 0.5
            x0, x1 = max(int(math.floor(ix)), 0), min(int(math.ceil(ix)), w - 1)
            dy, dx = iy - y0, ix - x0
            out[:, y, xx] = (x[:, y0, x0] * (1 - dy) * (1 - dx) + x[:, y1, x0] * dy * (1 - dx)
                             + x[:, y0, x1] * (1 - dy) * dx + x[:, y1, x1] * dy * dx)  # fmt: skip
    return out


def test_resize_bilinear_half_pixel_centres() -> None:
    x = np.random.default_rng(3).normal(size=(1, 4, 5, 2))
    with torch.no_grad():
        y = tf_resize_bilinear_x2(torch.from_numpy(x.transpose(0, 3, 1, 2))).numpy().transpose(0, 2, 3, 1)
    np.testing.assert_allclose(y, _tflite_resize_bilinear(x, 8, 10), atol=1e-12)
    # by hand: output row 1 samples source row 0.25 (0.75 row 0 + 0.25 row 1), column 0 samples -0.25 (clamped
    # to column 0); row 0 samples -0.25 and the last row 3.25 (both clamped to an edge row)
    np.testing.assert_allclose(y[0, 1, 0], 0.75 * x[0, 0, 0] + 0.25 * x[0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(y[0, 0, 0], x[0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(y[0, 7, 9], x[0, 3, 4], atol=1e-12)


def test_max_pool_valid_even_same_odd() -> None:
    x = torch.arange(36.0).reshape(1, 1, 6, 6)
    np.testing.assert_array_equal(tf_max_pool_2x2(x)[0, 0].numpy(), [[7, 9, 11], [19, 21, 23], [31, 33, 35]])
    y = torch.arange(9.0).reshape(1, 1, 3, 3)  # TF SAME: pad one row/column after, windows [0,1], [2]
    np.testing.assert_array_equal(tf_max_pool_2x2(y)[0, 0].numpy(), [[4, 5], [7, 8]])


@pytest.mark.parametrize("size", SUPPORTED_INPUT_SIZES)
def test_network_shapes(size: int) -> None:
    net = BlazePoseGhum(heatmaps=size == 256).eval()
    with torch.no_grad():
        out = net(torch.zeros(2, 3, size, size))
    assert out.landmarks.shape == (2, 39, 5) and out.world.shape == (2, 39, 3) and out.flag_logit.shape == (2,)
    assert (out.heatmaps is None) == (size != 256)
    if out.heatmaps is not None:
        assert out.heatmaps.shape == (2, 39, 64, 64)


def _fake_graph(model: BlazePoseGhum, rng: np.random.Generator) -> TfliteGraph:
    """A graph whose conv ops carry random weights in TFLite layouts, chained in the module's order."""
    acts = {None: 0, "relu": 1, "relu6": 3}
    ops, constants, names, n_t = [], {}, [], 0

    def tensor(name: str, value: np.ndarray | None = None) -> int:
        nonlocal n_t
        names.append(name)
        if value is not None:
            constants[n_t] = value.astype(np.float16)
        n_t += 1
        return n_t - 1

    prev = tensor("input")
    for k, layer in enumerate(model.encoder_convs()):
        o, i, kh, kw = layer.weight.shape
        w = rng.normal(size=(1, kh, kw, o)) if layer.depthwise else rng.normal(size=(o, kh, kw, i))
        wt, bt = tensor(f"w{k}", w), tensor(f"b{k}", rng.normal(size=o))
        out = tensor(["Identity", "Identity_4", "Identity_1"][k - 71] if k >= 71 else f"t{k}")
        pad = "same" if layer.tf_padding == "same" else "valid"
        options = {"stride": tuple(layer.stride), "padding": pad, "act": acts[layer.act], "dilation": (1, 1),
                   "multiplier": 1}  # fmt: skip
        ops.append(
            TfliteOp(len(ops), "DEPTHWISE_CONV_2D" if layer.depthwise else "CONV_2D", (prev, wt, bt), (out,), options)
        )
        prev = out if k < 71 else prev
    outs = tuple(names.index(n) for n in LANDMARK_OUTPUTS)
    return TfliteGraph(tuple(ops), tuple(names), tuple(() for _ in names), (0,), outs, constants)


def test_converter_copies_every_conv_in_layout() -> None:
    model = BlazePoseGhum()
    assert (
        len(model.encoder_convs()) == 74
    )  # of the graph's 96: the decoder's 9 and the segmentation's 13 are not on this path
    rng = np.random.default_rng(0)
    graph = _fake_graph(model, rng)
    load_from_graph(model, graph)
    layer, op = model.encoder_convs()[4], graph.ops[4]  # stage64's stride-2 depthwise
    assert layer.depthwise
    np.testing.assert_array_equal(
        layer.weight.detach().numpy(), depthwise_weight_from_tflite(graph.constant(op.inputs[1]))
    )
    head, hop = model.head_world, graph.ops[72]
    np.testing.assert_array_equal(head.weight.detach().numpy(), conv_weight_from_tflite(graph.constant(hop.inputs[1])))


def test_converter_rejects_a_mismatched_graph() -> None:
    model = BlazePoseGhum()
    graph = _fake_graph(model, np.random.default_rng(1))
    bad = list(graph.ops)
    bad[3] = TfliteOp(3, bad[3].kind, bad[3].inputs, bad[3].outputs, {**bad[3].options, "act": 0})  # drop a ReLU6
    with pytest.raises(Pose2RobotError, match="activation"):
        load_from_graph(model, TfliteGraph(tuple(bad), graph.names, graph.shapes, graph.inputs, graph.outputs,
                                           graph.constants))  # fmt: skip
