"""Pose accuracy metrics (pure numpy): PCK (LSP convention), MPJPE and PA-MPJPE.

* PCK@a: a joint is correct when its 2D error is below ``a x torso``, ``torso`` = distance from the right
  shoulder to the left hip of the *label* (the LSP convention), per image. Only labelled-visible joints count.
* MPJPE: mean Euclidean joint error after aligning roots (pelvis at the origin).
* PA-MPJPE: MPJPE after the best similarity transform (Procrustes: rotation, uniform scale, translation)
  of the prediction onto the label (Umeyama 1991).
"""

from __future__ import annotations

import numpy as np

from pose2robot.twins.human.joints import HumanJoint as J


def torso_size_px(keypoints_px: np.ndarray) -> np.ndarray:
    """(N, 15, 2) labels -> (N,) right-shoulder to left-hip distance."""
    return np.linalg.norm(keypoints_px[:, J.RIGHT_SHOULDER] - keypoints_px[:, J.LEFT_HIP], axis=-1)


def pck_hits(pred_px: np.ndarray, label_px: np.ndarray, visible: np.ndarray, alpha: float = 0.2) -> np.ndarray:
    """(N, 15) float: 1 correct, 0 wrong, NaN not counted (joint not visible or degenerate torso)."""
    err = np.linalg.norm(pred_px - label_px, axis=-1)
    thr = alpha * torso_size_px(label_px)[:, None]
    hits = (err <= thr).astype(np.float64)
    valid = visible.astype(bool) & (thr > 0.0)
    hits[~valid] = np.nan
    return hits


def pck(
    pred_px: np.ndarray,
    label_px: np.ndarray,
    visible: np.ndarray,
    alpha: float = 0.2,
    joints: tuple[J, ...] | None = None,
) -> float:
    """Mean PCK over counted joints (optionally restricted to ``joints``)."""
    hits = pck_hits(pred_px, label_px, visible, alpha)
    if joints is not None:
        hits = hits[:, list(joints)]
    return float(np.nanmean(hits)) if np.isfinite(hits).any() else float("nan")


def mpjpe(pred: np.ndarray, label: np.ndarray) -> float:
    """Root-aligned mean per-joint position error of (N, 15, 3) arrays (input unit)."""
    p = pred - pred[:, J.PELVIS : J.PELVIS + 1]
    g = label - label[:, J.PELVIS : J.PELVIS + 1]
    return float(np.linalg.norm(p - g, axis=-1).mean())


def procrustes_align(pred: np.ndarray, label: np.ndarray) -> np.ndarray:
    """(J, 3) prediction mapped by the similarity transform minimising its squared distance to ``label``."""
    mu_p, mu_g = pred.mean(axis=0), label.mean(axis=0)
    p, g = pred - mu_p, label - mu_g
    u, s, vt = np.linalg.svd(g.T @ p)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.diag([1.0, 1.0, d])
    rot = u @ fix @ vt
    scale = float((s * np.diag(fix)).sum() / max((p**2).sum(), 1e-12))
    return scale * p @ rot.T + mu_g


def pa_mpjpe(pred: np.ndarray, label: np.ndarray) -> float:
    """Procrustes-aligned MPJPE of (N, 15, 3) arrays."""
    aligned = np.stack([procrustes_align(p, g) for p, g in zip(pred, label, strict=True)])
    return float(np.linalg.norm(aligned - label, axis=-1).mean())
