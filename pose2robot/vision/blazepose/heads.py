"""Our 15-joint heads on the imported BlazePose trunk: :class:`BlazePoseSkeleton`.

Four 2x2 "VALID" convs on the regression tail's 288 @ 2x2 map (one per output kind, so that each weight
tensor has one scale: :func:`.finetune._param_groups`) give, per crop:

* ``coords`` (N, 15, 2): 2D joints in normalised crop units (0 and 1 are the crop edges, as PoseNet's);
* ``joints_3d`` (N, 15, 3): root-relative 3D joints in metres, in the crop's axes (x right, y down, z away);
* ``confidence_logits`` (N, 15) and ``person_logit`` (N,).

The imported heads stay (``aux``: the 39 landmarks, world landmarks and pose flag) as distillation targets
from the frozen original, so that fine-tuning does not forget. :func:`init_from_landmark_heads` sets the new
head to the linear map :data:`.landmarks.TO_OURS` of the imported ones (x, y, world; confidence the
mean visibility logit of the landmarks a joint comes from; person the pose flag): before fine-tuning its 2D
and 3D are exactly the zero-shot mapping.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from pose2robot.vision.blazepose.landmarks import TO_OURS
from pose2robot.vision.blazepose.layers import TfConv2d
from pose2robot.vision.blazepose.network import GRAPH_INPUT_SIZE, BlazePoseGhum, BlazePoseOutputs

N_JOINTS = 15


@dataclass(frozen=True)
class SkeletonOutputs:
    coords: torch.Tensor
    joints_3d: torch.Tensor
    confidence_logits: torch.Tensor
    person_logit: torch.Tensor
    aux: BlazePoseOutputs | None = None


class BlazePoseSkeleton(nn.Module):
    """The imported network plus our head (module docstring). ``forward(x, aux=False)``: (N, 3, S, S) RGB in
    [0, 1] -> :class:`SkeletonOutputs` (with the imported heads' outputs in ``aux`` when asked)."""

    def __init__(self, net: BlazePoseGhum | None = None) -> None:
        super().__init__()
        self.net = net if net is not None else BlazePoseGhum()
        self.head_2d = TfConv2d(288, 2 * N_JOINTS, 2, padding="valid")  # in pixels of a 256 crop, as the graph's
        self.head_3d = TfConv2d(288, 3 * N_JOINTS, 2, padding="valid")
        self.head_conf = TfConv2d(288, N_JOINTS, 2, padding="valid")
        self.head_person = TfConv2d(288, 1, 2, padding="valid")

    def forward(self, x: torch.Tensor, aux: bool = False) -> SkeletonOutputs:
        return self.from_encoder(self.net.trunk(x)[0], aux)

    def from_encoder(self, enc8: torch.Tensor, aux: bool = False) -> SkeletonOutputs:
        """The outputs from the trunk's 864-channel map (:meth:`.network.BlazePoseGhum.trunk`)."""
        f = self.net.regress(enc8)
        n = enc8.shape[0]
        c = self.head_2d(f).reshape(n, N_JOINTS, 2) / GRAPH_INPUT_SIZE
        j3 = self.head_3d(f).reshape(n, N_JOINTS, 3)
        conf, person = self.head_conf(f).reshape(n, N_JOINTS), self.head_person(f).reshape(n)
        extra = None
        if aux:
            net = self.net
            extra = BlazePoseOutputs(net.head_landmarks(f).reshape(n, -1, 5), net.head_world(f).reshape(n, -1, 3),
                                     net.head_flag(f).reshape(n))  # fmt: skip
        return SkeletonOutputs(c, j3, conf, person, extra)


def _bias(layer: TfConv2d) -> torch.Tensor:
    assert layer.bias is not None  # TfConv2d always has one
    return layer.bias


def init_from_landmark_heads(model: BlazePoseSkeleton) -> BlazePoseSkeleton:
    """Set the new heads from the imported heads (module docstring); returns the model."""
    net = model.net
    m = torch.from_numpy(TO_OURS.astype(np.float32))  # (15, 39)
    lw, lb = net.head_landmarks.weight.detach(), _bias(net.head_landmarks).detach()  # (195, 288, 2, 2), 39 x 5
    ww, wb = net.head_world.weight.detach(), _bias(net.head_world).detach()  # 39 x 3
    lw5, lb5 = lw.reshape(39, 5, *lw.shape[1:]), lb.reshape(39, 5)
    ww3, wb3 = ww.reshape(39, 3, *ww.shape[1:]), wb.reshape(39, 3)
    used = (m != 0).float()
    mean_vis = used / used.sum(dim=1, keepdim=True)
    parts = [
        (model.head_2d, torch.einsum("jl,lcihw->jcihw", m, lw5[:, :2]).flatten(0, 1), (m @ lb5[:, :2]).reshape(-1)),
        (model.head_3d, torch.einsum("jl,lcihw->jcihw", m, ww3).flatten(0, 1), (m @ wb3).reshape(-1)),
        (model.head_conf, torch.einsum("jl,lihw->jihw", mean_vis, lw5[:, 3]), mean_vis @ lb5[:, 3]),
        (model.head_person, net.head_flag.weight.detach(), _bias(net.head_flag).detach()),
    ]
    with torch.no_grad():
        for layer, weight, bias in parts:
            layer.weight.copy_(weight)
            _bias(layer).copy_(bias)
    return model


def skeleton_from_import(net: BlazePoseGhum) -> BlazePoseSkeleton:
    """A :class:`BlazePoseSkeleton` on the imported network, its head initialised from the imported heads."""
    return init_from_landmark_heads(BlazePoseSkeleton(net))
