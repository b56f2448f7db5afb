"""Lifter: PoseNet's 2D keypoints -> root-relative 3D joints, the ``lifter`` part of ``weights/posenet.pt``.

Run time only (the ``posenet`` backend, :class:`~pose2robot.vision.estimator.PoseEstimator`): the shipped
lifter was trained on motion capture alone, every mocap frame re-proportioned to a random body and seen
from a random camera, with noise on the 2D input standing in for the CNN's errors (the "simple baseline"
of Martinez et al., ICCV 2017). Its training (``pose2robot train-lifter``) was removed with PoseNet's
(issue 12): PoseNet and its lifter stay frozen at their shipped weights; weights/README.md keeps how they
were trained.

Input: 15 keypoints (pixels of any image), *normalised* by :func:`normalise_2d`: pelvis at the origin,
divided by the RMS distance of the joints from the pelvis (similarity-invariant: crop, image size and
focal length drop out). Output: 15 x 3 root-relative joints in the camera-aligned frame at the nominal
stature (:mod:`.skeleton3d`), i.e. the same convention as the CNN's 3D head, so either can feed
:func:`pose2robot.vision.skeleton3d.camera_to_body`.

Network: linear 30 -> W, then ``blocks`` residual blocks of two (linear W -> W, LayerNorm, ReLU, dropout)
layers, linear W -> 45. 1.09 M parameters at W = 512 (shipped); it runs in 0.30 ms per pose (traced and
frozen; median, one CPU thread, this 2-core machine).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from pose2robot.twins.human.joints import HumanJoint as J

N_JOINTS = 15


@dataclass(frozen=True)
class LifterConfig:
    width: int = 384
    blocks: int = 2
    dropout: float = 0.1


class Lifter(nn.Module):
    """MLP from normalised 2D keypoints (B, 15, 2) to root-relative 3D (B, 15, 3) (module docstring)."""

    def __init__(self, config: LifterConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or LifterConfig()
        w = cfg.width
        self.inp = nn.Linear(2 * N_JOINTS, w)
        self.blocks = nn.ModuleList(
            nn.Sequential(
                nn.Linear(w, w), nn.LayerNorm(w), nn.ReLU(), nn.Dropout(cfg.dropout),
                nn.Linear(w, w), nn.LayerNorm(w), nn.ReLU(), nn.Dropout(cfg.dropout),
            )
            for _ in range(cfg.blocks)
        )  # fmt: skip
        self.out = nn.Linear(w, 3 * N_JOINTS)

    def forward(self, kp2d_normalised: torch.Tensor) -> torch.Tensor:
        b = kp2d_normalised.shape[0]
        y = torch.relu(self.inp(kp2d_normalised.reshape(b, 2 * N_JOINTS)))
        for block in self.blocks:
            y = y + block(y)
        return self.out(y).reshape(b, N_JOINTS, 3)


def normalise_2d(kp_px: np.ndarray) -> np.ndarray:
    """(..., 15, 2) keypoints -> pelvis at the origin, unit RMS distance from the pelvis."""
    rel = kp_px - kp_px[..., J.PELVIS : J.PELVIS + 1, :]
    rms = np.sqrt(np.mean(np.sum(rel**2, axis=-1), axis=-1))[..., None, None]
    return rel / np.maximum(rms, 1e-9)


def load_lifter(state: dict) -> Lifter:
    """Lifter in eval mode from a saved dict (``model``, ``model_config``)."""
    model = Lifter(LifterConfig(**state["model_config"]))
    model.load_state_dict(state["model"])
    return model.eval()
