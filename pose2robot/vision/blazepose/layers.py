"""Torch layers with TensorFlow Lite semantics, as the BlazePose graph uses them (NCHW inside).

* TF "SAME" padding is asymmetric: along an axis of length ``n``, kernel ``k``, stride ``s``, the total
  padding is ``max((ceil(n / s) - 1) s + k - n, 0)``, of which ``total // 2`` goes before and the rest after
  (:func:`tf_same_padding`). For stride 1 and an odd kernel that is ``(k - 1) / 2`` on both sides, which a
  plain :class:`torch.nn.Conv2d` padding gives (and is faster); stride 2 pads at run time.
* ``RESIZE_BILINEAR`` with ``half_pixel_centers=True, align_corners=False`` samples the source at
  ``(i + 0.5) / f - 0.5``, clamped to the edge: torch's ``interpolate(mode="bilinear", align_corners=False)``.
* TFLite weight layouts: ``CONV_2D`` filters are OHWI (torch: OIHW); ``DEPTHWISE_CONV_2D`` filters are
  ``1HW(C*m)`` (torch: ``(C*m)1HW`` with ``groups=C``).
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


def tf_same_padding(n: int, k: int, s: int) -> tuple[int, int]:
    """(before, after) TF "SAME" padding of an axis of length ``n`` for kernel ``k`` and stride ``s``."""
    total = max((math.ceil(n / s) - 1) * s + k - n, 0)
    return total // 2, total - total // 2


def conv_weight_from_tflite(w_ohwi: np.ndarray) -> np.ndarray:
    """CONV_2D filter OHWI -> torch OIHW."""
    if w_ohwi.ndim != 4:
        raise ValueError(f"CONV_2D filter must be 4-D OHWI, got shape {w_ohwi.shape}")
    return np.ascontiguousarray(w_ohwi.transpose(0, 3, 1, 2))


def depthwise_weight_from_tflite(w_1hwo: np.ndarray) -> np.ndarray:
    """DEPTHWISE_CONV_2D filter 1HWO -> torch O1HW (``groups`` = input channels)."""
    if w_1hwo.ndim != 4 or w_1hwo.shape[0] != 1:
        raise ValueError(f"DEPTHWISE_CONV_2D filter must be 4-D 1HWO, got shape {w_1hwo.shape}")
    return np.ascontiguousarray(w_1hwo.transpose(3, 0, 1, 2))


class TfConv2d(nn.Conv2d):
    """Conv2d (plain or depthwise, ``depthwise=True``) with TF "SAME"/"VALID" padding and a fused activation
    (``"relu6"``, ``"relu"`` or ``None``); bias always present, as in the converted graph."""

    def __init__(
        self,
        cin: int,
        cout: int,
        kernel: int,
        stride: int = 1,
        padding: str = "same",
        act: str | None = None,
        depthwise: bool = False,
    ) -> None:
        if padding not in ("same", "valid", "explicit"):
            raise ValueError(f"padding must be 'same', 'valid' or 'explicit', got {padding!r}")
        if act not in ("relu6", "relu", None):
            raise ValueError(f"act must be 'relu6', 'relu' or None, got {act!r}")
        if depthwise and cin != cout:
            raise ValueError(f"a depthwise conv keeps its channels (multiplier 1), got {cin} -> {cout}")
        static = (kernel - 1) // 2 if (padding == "same" and stride == 1) or padding == "explicit" else 0
        super().__init__(cin, cout, kernel, stride, static, groups=cin if depthwise else 1, bias=True)
        self.tf_padding, self.act, self.depthwise = padding, act, depthwise
        self._dynamic_same = padding == "same" and stride > 1

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self._dynamic_same:
            k, s = self.kernel_size[0], self.stride[0]
            top, bottom = tf_same_padding(int(x.shape[-2]), k, s)
            left, right = tf_same_padding(int(x.shape[-1]), k, s)
            x = F.pad(x, (left, right, top, bottom))
        y = super().forward(x)
        if self.act == "relu6":
            return F.relu6(y)
        if self.act == "relu":
            return F.relu(y)
        return y


def tf_resize_bilinear_x2(x: torch.Tensor) -> torch.Tensor:
    """TFLite RESIZE_BILINEAR to twice the size, half-pixel centres, not corner-aligned."""
    return F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)


def tf_max_pool_2x2(x: torch.Tensor) -> torch.Tensor:
    """MAX_POOL_2D 2x2 stride 2 "VALID"; an odd size keeps its last row/column (TF "SAME"), which only
    other input sizes than the graph's 256 need (it is the same op where the size is even)."""
    return F.max_pool2d(x, 2, 2, ceil_mode=True)


class InvertedResidual(nn.Module):
    """MobileNetV2 block: 1x1 expand (ReLU6) -> depthwise k x k (ReLU6, stride 1 or 2) -> 1x1 project
    (linear), plus the input when stride 1 and channels kept. Stride 2 pads ``(k - 1) / 2`` on every side
    (the graph's explicit PAD before a "VALID" depthwise)."""

    def __init__(self, cin: int, hidden: int, cout: int, kernel: int, stride: int = 1) -> None:
        super().__init__()
        self.expand = TfConv2d(cin, hidden, 1, act="relu6")
        pad = "same" if stride == 1 else "explicit"
        self.depthwise = TfConv2d(hidden, hidden, kernel, stride, pad, act="relu6", depthwise=True)
        self.project = TfConv2d(hidden, cout, 1)
        self.residual = stride == 1 and cin == cout

    def convs(self) -> list[TfConv2d]:
        return [self.expand, self.depthwise, self.project]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.project(self.depthwise(self.expand(x)))
        return x + y if self.residual else y


class ResBlock(nn.Module):
    """Regression-tail block: ``relu6(x + pw(dw(x)))`` (depthwise 3x3 ReLU6, 1x1 linear)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.depthwise = TfConv2d(channels, channels, 3, act="relu6", depthwise=True)
        self.pointwise = TfConv2d(channels, channels, 1)

    def convs(self) -> list[TfConv2d]:
        return [self.depthwise, self.pointwise]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu6(x + self.pointwise(self.depthwise(x)))


class ResDown(nn.Module):
    """Regression-tail downsampling: ``relu6(maxpool2x2(x) + pw(dw_stride2_same(x)))``."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.depthwise = TfConv2d(channels, channels, 3, 2, "same", act="relu6", depthwise=True)
        self.pointwise = TfConv2d(channels, channels, 1)

    def convs(self) -> list[TfConv2d]:
        return [self.depthwise, self.pointwise]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu6(tf_max_pool_2x2(x) + self.pointwise(self.depthwise(x)))
