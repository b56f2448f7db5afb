"""MediaPipe's pose detector (``pose_detection.tflite``, mediapipe 0.10.14) as a torch module (NCHW inside).

An SSD-style single-shot detector on a 224 x 224 letterboxed image, RGB in [-1, 1]. Layout (channels @
resolution), as the graph has it:

* ``stem`` 3x3 stride-2 conv (ReLU6), 24 @ 112; ``block112`` depthwise 3x3 (ReLU6) + 1x1, 16 @ 112;
* MobileNetV2 inverted residuals: ``stage56`` 24 @ 56, ``stage28`` 40 @ 28, ``stage14`` 112 @ 14,
  ``stage7`` 192 @ 7; ``top7``: 1x1 expand + depthwise 3x3 (both ReLU6), 1152 @ 7;
* a feature pyramid: ``up14`` / ``up28`` (bilinear x2 + 1x1 ReLU6) added to the lateral ``skip14`` /
  ``skip28`` (depthwise 3x3 linear + 1x1 ReLU6), each followed by two :class:`LinearResBlock`;
* three heads on space-to-depth-inverted maps (:func:`depth_to_space_tf`, block 2): 24 @ 56, 48 @ 28,
  288 @ 14, each a stride-2 depthwise 3x3 + 1x1 to 2 / 2 / 6 anchors per cell of the 28 / 14 / 7 grids:
  2254 anchors in all, a score logit and 12 regression values each (box centre x, y, width, height and
  4 keypoints x, y, in input pixels relative to the anchor; :mod:`.detection` decodes them).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from pose2robot.vision.blazepose.layers import InvertedResidual, TfConv2d, tf_resize_bilinear_x2

DETECTOR_INPUT_SIZE = 224
N_ANCHORS = 2254
N_REGRESSION = 12


def depth_to_space_tf(x: torch.Tensor, block: int = 2) -> torch.Tensor:
    """TFLite ``DEPTH_TO_SPACE`` (TF's "DCR" order) on NCHW: output ``(c, h b + i, w b + j)`` is input
    channel ``(i b + j) C + c`` at ``(h, w)``. (torch's ``pixel_shuffle`` reads channel ``c b b + i b + j``.)"""
    n, cin, h, w = x.shape
    c = cin // (block * block)
    y = x.reshape(n, block, block, c, h, w).permute(0, 3, 4, 1, 5, 2)
    return y.reshape(n, c, h * block, w * block)


class LinearResBlock(nn.Module):
    """``relu6(x + pw(dw(x)))`` with a linear depthwise 3x3 and a linear 1x1 (the pyramid's blocks)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.depthwise = TfConv2d(channels, channels, 3, depthwise=True)
        self.pointwise = TfConv2d(channels, channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.clamp(x + self.pointwise(self.depthwise(x)), 0.0, 6.0)


class DetectionHead(nn.Module):
    """Scores and regressions of one grid: two stride-2 depthwise 3x3 ("explicit" pad 1) + 1x1 branches."""

    def __init__(self, channels: int, anchors: int) -> None:
        super().__init__()
        self.cls_depthwise = TfConv2d(channels, channels, 3, 2, "explicit", depthwise=True)
        self.cls = TfConv2d(channels, anchors, 1)
        self.reg_depthwise = TfConv2d(channels, channels, 3, 2, "explicit", depthwise=True)
        self.reg = TfConv2d(channels, anchors * N_REGRESSION, 1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        n = x.shape[0]
        scores = self.cls(self.cls_depthwise(x)).permute(0, 2, 3, 1).reshape(n, -1)
        boxes = self.reg(self.reg_depthwise(x)).permute(0, 2, 3, 1).reshape(n, -1, N_REGRESSION)
        return scores, boxes


def _ir(m: nn.Module) -> InvertedResidual:
    assert isinstance(m, InvertedResidual)
    return m


def _tfs(seq: nn.Sequential) -> list[TfConv2d]:
    out = [m for m in seq if isinstance(m, TfConv2d)]
    assert len(out) == len(seq)
    return out


def _stage(specs: list[tuple[int, int, int, int, int]]) -> nn.Sequential:
    return nn.Sequential(*(InvertedResidual(*s) for s in specs))


@dataclass(frozen=True)
class DetectorOutputs:
    """``score_logits`` (N, 2254); ``regression`` (N, 2254, 12), anchor order = the graph's (grid 28, 14,
    7; row-major cells; anchors of a cell consecutive)."""

    score_logits: torch.Tensor
    regression: torch.Tensor


class BlazePoseDetectorNet(nn.Module):
    """The detector network of the module docstring; input (N, 3, 224, 224) RGB in [-1, 1]."""

    def __init__(self) -> None:
        super().__init__()
        self.stem = TfConv2d(3, 24, 3, 2, "explicit", act="relu6")
        self.block112 = nn.Sequential(TfConv2d(24, 24, 3, act="relu6", depthwise=True), TfConv2d(24, 16, 1))
        self.stage56 = _stage([(16, 64, 24, 3, 2), (24, 144, 24, 3, 1)])
        self.stage28 = _stage([(24, 144, 40, 5, 2), (40, 240, 40, 5, 1)])
        self.stage14 = _stage([(40, 240, 80, 3, 2), (80, 480, 80, 3, 1), (80, 480, 80, 3, 1),
                               (80, 480, 112, 5, 1), (112, 672, 112, 5, 1), (112, 672, 112, 5, 1)])  # fmt: skip
        self.stage7 = _stage([(112, 672, 192, 5, 2)] + [(192, 1152, 192, 5, 1)] * 3)
        self.top7 = nn.Sequential(TfConv2d(192, 1152, 1, act="relu6"),
                                  TfConv2d(1152, 1152, 3, act="relu6", depthwise=True))  # fmt: skip
        self.skip28 = nn.Sequential(TfConv2d(40, 40, 3, depthwise=True), TfConv2d(40, 96, 1, act="relu6"))
        self.skip14 = nn.Sequential(TfConv2d(112, 112, 3, depthwise=True), TfConv2d(112, 192, 1, act="relu6"))
        self.up14 = TfConv2d(1152, 192, 1, act="relu6")
        self.fuse14 = nn.Sequential(LinearResBlock(192), LinearResBlock(192))
        self.up28 = TfConv2d(192, 96, 1, act="relu6")
        self.fuse28 = nn.Sequential(LinearResBlock(96), LinearResBlock(96))
        self.head28 = DetectionHead(24, 2)
        self.head14 = DetectionHead(48, 2)
        self.head7 = DetectionHead(288, 6)

    def graph_order_convs(self) -> list[TfConv2d]:
        """The convolutions in the order the graph runs them (its branches interleave): the converter pairs
        them with the graph's CONV_2D / DEPTHWISE_CONV_2D ops one to one."""
        s14, s7 = [_ir(m) for m in self.stage14], [_ir(m) for m in self.stage7]
        out = [self.stem, *_tfs(self.block112)]
        for block in [*self.stage56, *self.stage28]:
            out += _ir(block).convs()
        out += [s14[0].expand, *_tfs(self.skip28), s14[0].depthwise, s14[0].project]
        for ir in s14[1:]:
            out += ir.convs()
        out += [s7[0].expand, *_tfs(self.skip14), s7[0].depthwise, s7[0].project]
        for ir in s7[1:]:
            out += ir.convs()
        out += [*_tfs(self.top7), self.up14]
        for res in [*self.fuse14, self.up28, *self.fuse28]:
            out += [res] if isinstance(res, TfConv2d) else [res.depthwise, res.pointwise]
        for head in (self.head28, self.head14, self.head7):
            out += [head.cls_depthwise, head.cls, head.reg_depthwise, head.reg]
        return out

    def forward(self, x: torch.Tensor) -> DetectorOutputs:
        x = self.stage56(self.block112(self.stem(x)))
        f28 = self.stage28(x)
        f14 = self.stage14(f28)
        t7 = self.top7(self.stage7(f14))
        p14 = self.fuse14(self.skip14(f14) + self.up14(tf_resize_bilinear_x2(t7)))
        p28 = self.fuse28(self.skip28(f28) + self.up28(tf_resize_bilinear_x2(p14)))
        parts = [self.head28(depth_to_space_tf(p28)), self.head14(depth_to_space_tf(p14)),
                 self.head7(depth_to_space_tf(t7))]  # fmt: skip
        return DetectorOutputs(torch.cat([p[0] for p in parts], 1), torch.cat([p[1] for p in parts], 1))
