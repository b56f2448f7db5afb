"""Training losses of PoseNet as plain functions (torch tensors in, scalar tensors out).

Shapes: B crops, J = 15 joints, M x M heatmaps. Masks are float (B, J) in {0, 1}; every loss is a mean over
the unmasked entries (0 when none). Coordinates are normalised crop units (``model.soft_argmax``).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from pose2robot.vision.model import PoseNetOutput


@dataclass(frozen=True)
class LossWeights:
    heatmap: float = 1.0
    coords: float = 1.0
    joints_3d: float = 4.0
    confidence: float = 0.2
    person: float = 0.5
    heatmap_sigma_cells: float = 1.0
    confident_error: float = 0.04  # a joint counts as well located within this normalised distance


def _masked_mean(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return (values * mask).sum() / mask.sum().clamp(min=1.0)


def gaussian_targets(coords: torch.Tensor, size: int, sigma_cells: float) -> torch.Tensor:
    """(B, J, 2) normalised coords -> (B, J, M, M) Gaussian distributions (each sums to 1) on cell centres."""
    centres = (torch.arange(size, dtype=coords.dtype, device=coords.device) + 0.5) / size
    s = sigma_cells / size
    gx = torch.exp(-0.5 * ((centres - coords[..., 0:1]) / s) ** 2)  # (B, J, M)
    gy = torch.exp(-0.5 * ((centres - coords[..., 1:2]) / s) ** 2)
    g = gy.unsqueeze(-1) * gx.unsqueeze(-2)
    return g / g.sum(dim=(-2, -1), keepdim=True).clamp(min=1e-12)


def heatmap_loss(logits: torch.Tensor, coords: torch.Tensor, mask: torch.Tensor, sigma_cells: float) -> torch.Tensor:
    """Cross-entropy ``-sum_p T(p) log softmax(L)(p)`` against a Gaussian at the label (shapes as above)."""
    b, j, m, _ = logits.shape
    target = gaussian_targets(coords, m, sigma_cells)
    logp = F.log_softmax(logits.reshape(b, j, m * m), dim=-1).reshape(b, j, m, m)
    return _masked_mean(-(target * logp).sum(dim=(-2, -1)), mask)


def coords_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, size: int) -> torch.Tensor:
    """L1 (robust) distance in heatmap cells between soft-argmax and label coordinates."""
    return _masked_mean((pred - target).abs().sum(dim=-1) * size, mask)


def joints_3d_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """L1 in metres on (B, J, 3) root-relative joints, over joints of samples with 3D labels."""
    return _masked_mean((pred - target).abs().sum(dim=-1), mask)


def pose_losses(
    out: PoseNetOutput,
    coords: torch.Tensor,
    visible: torch.Tensor,
    joints_3d: torch.Tensor,
    has_3d: torch.Tensor,
    person: torch.Tensor,
    w: LossWeights,
) -> dict[str, torch.Tensor]:
    """All terms and their weighted sum ``"total"``; labels as made by :mod:`pose2robot.vision.augment`."""
    m = out.heatmap_logits.shape[-1]
    vis = visible.float()
    mask_3d = (has_3d.float() * person.float()).unsqueeze(1).expand_as(vis)
    pos = person.float().unsqueeze(1).expand_as(vis)
    err = (out.coords_2d.detach() - coords).norm(dim=-1)
    conf_target = vis * (err < w.confident_error).float()
    terms = {
        "heatmap": heatmap_loss(out.heatmap_logits, coords, vis, w.heatmap_sigma_cells),
        "coords": coords_loss(out.coords_2d, coords, vis, m),
        "joints_3d": joints_3d_loss(out.joints_3d, joints_3d, mask_3d),
        "confidence": _masked_mean(
            F.binary_cross_entropy_with_logits(out.confidence_logits, conf_target, reduction="none"), pos
        ),
        "person": F.binary_cross_entropy_with_logits(out.person_logit, person.float()),
    }
    terms["total"] = sum(getattr(w, k) * v for k, v in terms.items())
    return terms
