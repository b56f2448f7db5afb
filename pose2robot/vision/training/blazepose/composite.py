"""Two labelled people in one photo: the composite test set and whose skeleton an estimate is. Pure numpy.

* :func:`person_tile`: one labelled person cut out of its photo as a square tile (the labelled box of the
  visible joints, scaled so it fills ``fill`` of the tile, centred; grey outside the photo) with its labels
  moved along; :func:`compose` puts two tiles side by side (``gap`` px of grey between them).
* :func:`attribute`: which person a skeleton (15 joints, image px) belongs to and whether it mixes them.
  PCK@0.2 against each person (LSP joints, visible labels, each person's own torso size). A joint *sits on*
  a person when its distance to that person's nearest visible labelled joint (any joint: left/right swaps
  stay with their owner) is smaller than to the other person's (ties: the second person). The skeleton
  *belongs to* (``chosen``) the person most of its 14 LSP joints sit on (ties: the higher PCK); it *mixes
  people* when at least :data:`MIXED_JOINTS` (3) of them sit on the other one. (Chosen by where the joints
  are, not by PCK: a PCK threshold scales with each person's labelled torso, which LSPET's placeholder
  coordinates of unseen joints can inflate.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.metrics import pck_hits
from pose2robot.vision.geometry import apply_affine, crop_transform, person_box, warp
from pose2robot.vision.training.lspet import LSPET_ORDER

MIXED_JOINTS = 3
GREY = 114
_LSP = list(LSPET_ORDER)


@dataclass(frozen=True, eq=False)
class Labelled:
    """An image with one or more labelled people: ``image`` (H, W, 3) uint8, ``keypoints_px`` (P, 15, 2),
    ``visible`` (P, 15) bool."""

    image: np.ndarray
    keypoints_px: np.ndarray
    visible: np.ndarray


def person_tile(image: np.ndarray, keypoints_px: np.ndarray, visible: np.ndarray, size: int = 288,
                fill: float = 0.75) -> Labelled:  # fmt: skip
    """One person (15 joints, image px; visibility flags) as a ``size`` square tile (module docstring)."""
    if not 0.1 <= fill <= 1.0:
        raise ValueError(f"fill must be in [0.1, 1], got {fill}")
    box = person_box(np.asarray(keypoints_px, float), np.asarray(visible, float))
    affine = crop_transform(box.centre_px, max(box.size_px, 8.0) / fill, size)
    kp = apply_affine(affine, np.asarray(keypoints_px, float))
    return Labelled(warp(image, affine, size), kp[None], np.asarray(visible, bool)[None])


def compose(left: Labelled, right: Labelled, gap: int = 0) -> Labelled:
    """``left`` and ``right`` (tiles of equal height) side by side; the people of both, left first."""
    if left.image.shape[0] != right.image.shape[0]:
        raise ValueError(f"tiles of equal height required, got {left.image.shape[0]} and {right.image.shape[0]}")
    h = left.image.shape[0]
    dx = left.image.shape[1] + gap
    canvas = np.full((h, dx + right.image.shape[1], 3), GREY, np.uint8)
    canvas[:, : left.image.shape[1]] = left.image
    canvas[:, dx:] = right.image
    kp = np.concatenate([left.keypoints_px, right.keypoints_px + [dx, 0.0]])
    return Labelled(canvas, kp, np.concatenate([left.visible, right.visible]))


@dataclass(frozen=True)
class Attribution:
    """``pck`` (PCK@0.2 against each of the two people), ``chosen`` (0 or 1), ``joints_on_other`` (how many
    of the 14 LSP joints sit on the other person), ``mixed`` (``joints_on_other >= MIXED_JOINTS``)."""

    pck: tuple[float, float]
    chosen: int
    joints_on_other: int
    mixed: bool


def pck_person(skeleton_px: np.ndarray, keypoints_px: np.ndarray, visible: np.ndarray) -> float:
    """PCK@0.2 of one skeleton (15, 2) against one person's labels (15, 2) / (15,): LSP joints, visible
    labels (0 when none counts)."""
    hits = pck_hits(np.asarray(skeleton_px, float)[None], np.asarray(keypoints_px, float)[None],
                    np.asarray(visible, bool)[None], 0.2)[0, _LSP]  # fmt: skip
    return float(np.nanmean(hits)) if np.any(~np.isnan(hits)) else 0.0


def _nearest(points: np.ndarray, labels: np.ndarray, visible: np.ndarray) -> np.ndarray:
    pts = labels[visible] if visible.any() else labels
    return np.asarray(np.linalg.norm(points[:, None, :] - pts[None, :, :], axis=-1).min(axis=1))


def attribute(skeleton_px: np.ndarray, keypoints_px: np.ndarray, visible: np.ndarray) -> Attribution:
    """Whose ``skeleton_px`` (15, 2) is among the two people ``keypoints_px`` (2, 15, 2) / ``visible`` (2, 15)."""
    sk = np.asarray(skeleton_px, float)
    kp, vis = np.asarray(keypoints_px, float), np.asarray(visible, bool)
    if kp.shape != (2, 15, 2) or vis.shape != (2, 15) or sk.shape != (15, 2):
        raise ValueError(f"expected (15, 2), (2, 15, 2), (2, 15); got {sk.shape}, {kp.shape}, {vis.shape}")
    pck = [pck_person(sk, kp[p], vis[p]) for p in range(2)]
    d = [_nearest(sk[_LSP], kp[p], vis[p]) for p in range(2)]
    on = [int(np.sum(d[0] < d[1])), 0]
    on[1] = len(_LSP) - on[0]
    chosen = 0 if (on[0], pck[0]) >= (on[1], pck[1]) else 1
    return Attribution((pck[0], pck[1]), chosen, on[1 - chosen], on[1 - chosen] >= MIXED_JOINTS)
