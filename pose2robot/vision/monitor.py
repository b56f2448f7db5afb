"""Quick validation used during training (a monitor, not the reported evaluation).

PCK@0.2 on the LSPET validation split from tight crops (1.35 x the labelled person's box) of the cached
images (``pck02``: what the refine pass can reach) and from the whole images letterboxed (``pck02_whole``:
the find pass), person-present accuracy on those crops plus an equal number of fixed procedural negatives, and
root-aligned MPJPE (``mpjpe_root_mm``, nominal stature) on held-out synthetic renders when given. The reported
figures come from :mod:`pose2robot.vision.training.evaluate`, which runs the full estimate path on the original photos.
"""

from __future__ import annotations

import numpy as np
import torch

from pose2robot.metrics import mpjpe_root, pck
from pose2robot.vision.augment import procedural_negative
from pose2robot.vision.cache import ImageBank
from pose2robot.vision.geometry import (
    apply_affine,
    crop_transform,
    letterbox_transform,
    person_box,
    to_normalised,
    warp,
)
from pose2robot.vision.model import PoseNet

TIGHT_SCALE = 1.35


def _crops(bank: ImageBank, index: np.ndarray, size: int, whole: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Tight (or, with ``whole``, letterboxed whole-image) crops (n, S, S, 3) and the affines (n, 2, 3) used."""
    crops, affines = [], []
    for i in index:
        if whole:
            height, width = bank.images[i].shape[:2]
            a = letterbox_transform(height, width, size)
        else:
            box = person_box(bank.keypoints_px[i], bank.visible[i])
            a = crop_transform(box.centre_px, TIGHT_SCALE * box.size_px, size)
        crops.append(warp(np.ascontiguousarray(bank.images[i]), a, size))
        affines.append(a)
    return np.stack(crops), np.stack(affines)


@torch.inference_mode()
def predict_crops(model: PoseNet, crops: np.ndarray, device: torch.device, batch: int = 64) -> dict[str, np.ndarray]:
    """Run the model on (n, S, S, 3) uint8 crops; returns numpy coords (n, 15, 2), joints_3d, person prob."""
    outs: dict[str, list[np.ndarray]] = {"coords": [], "joints_3d": [], "person": [], "confidence": []}
    for k in range(0, len(crops), batch):
        x = torch.from_numpy(crops[k : k + batch]).to(device).permute(0, 3, 1, 2).float().div_(255.0)
        o = model(x.contiguous(memory_format=torch.channels_last))
        outs["coords"].append(o.coords_2d.cpu().numpy())
        outs["joints_3d"].append(o.joints_3d.cpu().numpy())
        outs["person"].append(torch.sigmoid(o.person_logit).cpu().numpy())
        outs["confidence"].append(torch.sigmoid(o.confidence_logits).cpu().numpy())
    return {k: np.concatenate(v) for k, v in outs.items()}


def quick_validation(
    model: PoseNet, lspet: ImageBank, val_index: np.ndarray, synth_val: ImageBank | None, device: torch.device
) -> dict[str, float]:
    """Monitor metrics (see module docstring); leaves the model in eval mode."""
    model.eval()
    size = model.config.input_size
    pcks = {}
    for key, whole in (("pck02_whole", True), ("pck02", False)):
        crops, affines = _crops(lspet, val_index, size, whole)
        pred = predict_crops(model, crops, device)
        pairs = zip(affines, val_index, strict=True)
        label_norm = np.stack([to_normalised(apply_affine(a, lspet.keypoints_px[i]), size) for a, i in pairs])
        # PCK is scale-free: compare in normalised crop units against labels mapped the same way
        pcks[key] = pck(pred["coords"], label_norm, lspet.visible[val_index])
    rng = np.random.default_rng(1234)
    negatives = np.stack([procedural_negative(rng, size) for _ in range(max(8, len(val_index) // 4))])
    neg = predict_crops(model, negatives, device)
    correct = np.concatenate([pred["person"] > 0.5, neg["person"] < 0.5])
    mpjpe_mm = float("nan")
    if synth_val is not None and len(synth_val) and synth_val.joints_3d is not None:  # NaN: no 3D labels
        idx = np.arange(min(len(synth_val), 1000))
        s_crops, _ = _crops(synth_val, idx, size)
        s_pred = predict_crops(model, s_crops, device)
        mpjpe_mm = 1000.0 * mpjpe_root(s_pred["joints_3d"], synth_val.joints_3d[idx])
    return {**pcks, "person_acc": float(correct.mean()), "mpjpe_root_mm": mpjpe_mm}
