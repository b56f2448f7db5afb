"""PoseNet: a small convolutional encoder-decoder from one RGB crop to 2D + 3D joints (the nn.Module alone).

Input ``(B, 3, S, S)`` float RGB in [0, 1] (``S`` = :attr:`PoseNetConfig.input_size`, a multiple of 16).
Encoder: a stride-2 stem and inverted-residual (MobileNetV2-style) stages down to stride 16, a few blocks at
stride 16 for receptive field. Decoder: two (bilinear x2 upsample + skip + depthwise-separable conv) steps
back to stride 4, i.e. ``S/4 x S/4`` maps. Heads (1x1 convs on the stride-4 features):

* 15 heatmap logits ``L_j``; ``H_j = softmax(L_j)`` over the map. 2D joints by integral regression
  (soft-argmax) ``u_j = sum_p H_j(p) u(p)`` with ``u(p)`` the map cell centres in *normalised crop units*
  (0 = left/top edge of the crop, 1 = right/bottom edge).
* 15 x 3 location maps ``X_j, Y_j, Z_j`` integrated with the same ``H_j``: root-relative 3D joint positions in
  the camera-aligned frame (x right, y down, z away from the camera), metres for a person scaled to the
  nominal stature (:mod:`pose2robot.vision.skeleton3d`).
* 15 confidence logit maps integrated with ``H_j``: per-joint confidence (visible and well located).
* a person-present logit from globally pooled stride-16 features.

Output is a :class:`PoseNetOutput` of tensors; the numpy-side decoding lives in the estimator.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

NUM_JOINTS = 15


@dataclass(frozen=True)
class PoseNetConfig:
    """Architecture hyper-parameters (stored in every checkpoint)."""

    input_size: int = 128
    width: tuple[int, ...] = (16, 24, 32, 64, 96)  # stem, stride 4, 8, 16 (twice)
    blocks: tuple[int, ...] = (2, 3, 3, 3)  # inverted-residual blocks at stride 4, 8, 16, 16
    expand: int = 3
    decoder_width: int = 64
    num_joints: int = NUM_JOINTS

    def __post_init__(self) -> None:
        if self.input_size % 16 or self.input_size < 64:
            raise ValueError(f"input_size must be a multiple of 16 and >= 64, got {self.input_size}")
        if len(self.width) != 5 or len(self.blocks) != 4:
            raise ValueError("width needs 5 entries and blocks 4")
        if self.expand < 1 or min(self.blocks) < 1:
            raise ValueError(f"expand and every block count must be >= 1, got {self.expand}, {self.blocks}")

    @classmethod
    def from_dict(cls, fields: Mapping[str, Any]) -> PoseNetConfig:
        """From the ``model_config`` dict of a checkpoint (lists, as a checkpoint may store them, -> tuples)."""
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in dict(fields).items()}
        return cls(**values)

    @property
    def heatmap_size(self) -> int:
        return self.input_size // 4


@dataclass(frozen=True)
class PoseNetOutput:
    """Network outputs for a batch of B crops, J joints, heatmaps of M x M."""

    heatmap_logits: torch.Tensor  # (B, J, M, M)
    coords_2d: torch.Tensor  # (B, J, 2) normalised crop units (x, y) in [0, 1]
    joints_3d: torch.Tensor  # (B, J, 3) root-relative camera-aligned, nominal-stature metres
    confidence_logits: torch.Tensor  # (B, J)
    person_logit: torch.Tensor  # (B,)


class InvertedResidual(nn.Module):
    """1x1 expand -> 3x3 depthwise (stride s) -> 1x1 project, residual when shapes agree."""

    def __init__(self, c_in: int, c_out: int, stride: int, expand: int) -> None:
        super().__init__()
        hidden = c_in * expand
        self.use_residual = stride == 1 and c_in == c_out
        self.body = nn.Sequential(
            nn.Conv2d(c_in, hidden, 1, bias=False),
            nn.BatchNorm2d(hidden),
            nn.ReLU6(inplace=True),
            nn.Conv2d(hidden, hidden, 3, stride, 1, groups=hidden, bias=False),
            nn.BatchNorm2d(hidden),
            nn.ReLU6(inplace=True),
            nn.Conv2d(hidden, c_out, 1, bias=False),
            nn.BatchNorm2d(c_out),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.body(x)
        return x + y if self.use_residual else y


def _separable(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_in, 3, 1, 1, groups=c_in, bias=False),
        nn.BatchNorm2d(c_in),
        nn.ReLU(inplace=True),
        nn.Conv2d(c_in, c_out, 1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


def _stage(c_in: int, c_out: int, n: int, stride: int, expand: int) -> nn.Sequential:
    layers = [InvertedResidual(c_in, c_out, stride, expand)]
    layers += [InvertedResidual(c_out, c_out, 1, expand) for _ in range(n - 1)]
    return nn.Sequential(*layers)


def soft_argmax(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Integral regression over (B, J, M, M) logits.

    Returns ``(probabilities (B, J, M, M), coords (B, J, 2))`` with coords ``(x, y)`` the expectation of the
    cell centres ``((i + 0.5) / M)`` under ``softmax`` over each map, in normalised units [0, 1].
    """
    b, j, h, w = logits.shape
    prob = F.softmax(logits.reshape(b, j, h * w), dim=-1).reshape(b, j, h, w)
    xs = (torch.arange(w, dtype=logits.dtype, device=logits.device) + 0.5) / w
    ys = (torch.arange(h, dtype=logits.dtype, device=logits.device) + 0.5) / h
    x = (prob.sum(dim=2) * xs).sum(dim=-1)
    y = (prob.sum(dim=3) * ys).sum(dim=-1)
    return prob, torch.stack([x, y], dim=-1)


class PoseNet(nn.Module):
    """Encoder-decoder with integral 2D/3D joint heads and a person-present head (module docstring)."""

    def __init__(self, config: PoseNetConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or PoseNetConfig()
        w, nb, e = cfg.width, cfg.blocks, cfg.expand
        self.stem = nn.Sequential(nn.Conv2d(3, w[0], 3, 2, 1, bias=False), nn.BatchNorm2d(w[0]), nn.ReLU6(inplace=True))
        self.stage4 = _stage(w[0], w[1], nb[0], 2, e)  # stride 4
        self.stage8 = _stage(w[1], w[2], nb[1], 2, e)  # stride 8
        self.stage16 = nn.Sequential(_stage(w[2], w[3], nb[2], 2, e), _stage(w[3], w[4], nb[3], 1, e))
        d = cfg.decoder_width
        self.reduce16 = nn.Sequential(nn.Conv2d(w[4], d, 1, bias=False), nn.BatchNorm2d(d), nn.ReLU(True))
        self.skip8 = nn.Sequential(nn.Conv2d(w[2], d, 1, bias=False), nn.BatchNorm2d(d))
        self.up8 = _separable(d, d)
        self.skip4 = nn.Sequential(nn.Conv2d(w[1], d, 1, bias=False), nn.BatchNorm2d(d))
        self.up4 = _separable(d, d)
        nj = cfg.num_joints
        self.heatmap_head = nn.Conv2d(d, nj, 1)
        self.location_head = nn.Conv2d(d, 3 * nj, 1)
        self.confidence_head = nn.Conv2d(d, nj, 1)
        self.person_head = nn.Linear(w[4], 1)

    def check_input(self, x: torch.Tensor) -> None:
        s = self.config.input_size
        if x.ndim != 4 or x.shape[1] != 3 or x.shape[2] != s or x.shape[3] != s:
            raise ValueError(f"PoseNet expects (B, 3, {s}, {s}) RGB in [0, 1], got {tuple(x.shape)}")

    def forward(self, x: torch.Tensor) -> PoseNetOutput:
        self.check_input(x)
        x = (x - 0.45) / 0.25
        f4 = self.stage4(self.stem(x))
        f8 = self.stage8(f4)
        f16 = self.stage16(f8)
        person_logit = self.person_head(f16.mean(dim=(2, 3))).squeeze(-1)
        y = self.reduce16(f16)
        y = self.up8(F.interpolate(y, scale_factor=2.0, mode="bilinear", align_corners=False) + self.skip8(f8))
        y = self.up4(F.interpolate(y, scale_factor=2.0, mode="bilinear", align_corners=False) + self.skip4(f4))
        logits = self.heatmap_head(y)
        prob, coords = soft_argmax(logits)
        b, nj, m, _ = logits.shape
        loc = self.location_head(y).reshape(b, nj, 3, m, m)
        joints_3d = (loc * prob.unsqueeze(2)).sum(dim=(3, 4))
        conf = (self.confidence_head(y) * prob).sum(dim=(2, 3))
        return PoseNetOutput(logits, coords, joints_3d, conf, person_logit)
