"""Fine-tuning samples: LSPET photos cropped as the estimator crops them (MediaPipe's ROI), augmented.

The crop of a labelled person mimics :class:`~.estimator.BlazePoseEstimator`: centred on the mid-hips (the
visible joints' box centre when a hip is unlabelled), side ``scale x 2 r`` with ``r`` the farthest visible
joint from the centre, turned so that mid-hips -> neck points up. Augmentation covers what the finder's
rough joints do to that crop: ``scale`` uniform in ``scale_range``, centre jitter (``shift`` x side, normal),
rotation jitter (normal, ``rotation_sigma_deg``; with ``p_axis_aligned`` no upright turn at all), horizontal
flip with left/right swap, brightness/contrast jitter. Sample ``i`` of epoch ``e`` is drawn from the seed
``[seed, e, i]``: resumable and reproducible.

Labels: ``coords`` (15, 2) normalised crop units, ``visible`` (15,) bool.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.augment import SWAP
from pose2robot.vision.blazepose.landmarks import upright_rotation_deg
from pose2robot.vision.geometry import apply_affine, crop_transform, to_normalised, warp_downscale
from pose2robot.vision.image_io import read_image
from pose2robot.vision.lspet import LspetSet


@dataclass(frozen=True)
class CropAugment:
    scale_range: tuple[float, float] = (1.3, 2.1)
    shift: float = 0.06
    rotation_sigma_deg: float = 15.0
    p_axis_aligned: float = 0.15
    p_flip: float = 0.5
    colour: float = 0.2


def crop_geometry(kp: np.ndarray, vis: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(centre px, radius px, upright rotation deg) of a labelled person from its visible joints."""
    pts = kp[vis] if vis.any() else kp
    if vis[J.LEFT_HIP] and vis[J.RIGHT_HIP]:
        centre = 0.5 * (kp[J.LEFT_HIP] + kp[J.RIGHT_HIP])
    else:
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(max(np.max(np.linalg.norm(pts - centre, axis=-1)), 4.0))
    top = kp[J.NECK] if vis[J.NECK] else (kp[J.HEAD] if vis[J.HEAD] else centre - [0.0, 1.0])
    return centre, radius, upright_rotation_deg(centre, top)


def make_crop(
    rgb: np.ndarray, kp: np.ndarray, vis: np.ndarray, size: int, rng: np.random.Generator, aug: CropAugment | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(crop (S, S, 3) uint8, coords (15, 2) normalised, visible (15,)) of one labelled photo; ``aug`` None:
    the plain crop at the middle of the scale range."""
    centre, radius, rot = crop_geometry(kp, vis)
    flip = False
    if aug is None:
        side = 2.0 * radius * float(np.mean(CropAugment().scale_range))
    else:
        side = 2.0 * radius * float(rng.uniform(*aug.scale_range))
        centre = centre + rng.normal(0.0, aug.shift * side, 2)
        rot = 0.0 if rng.random() < aug.p_axis_aligned else rot + float(rng.normal(0.0, aug.rotation_sigma_deg))
        flip = bool(rng.random() < aug.p_flip)
    affine = crop_transform(centre, side, size, rot, flip)
    crop = warp_downscale(rgb, affine, size)
    coords = to_normalised(apply_affine(affine, kp), size).astype(np.float32)
    visible = vis.copy()
    if flip:
        coords, visible = coords[SWAP], visible[SWAP]
    if aug is not None and aug.colour > 0:
        gain = 1.0 + rng.uniform(-aug.colour, aug.colour)
        bias = 255.0 * rng.uniform(-aug.colour, aug.colour) / 2
        crop = cv2.convertScaleAbs(crop, alpha=gain, beta=bias)
    inside = np.all((coords >= 0.0) & (coords <= 1.0), axis=-1)
    return crop, coords, visible & inside


class LspetCrops:
    """Indexable samples of ``data[index]`` for epoch ``epoch`` (see the module docstring)."""

    def __init__(self, data: LspetSet, size: int, seed: int, aug: CropAugment | None) -> None:
        self.data, self.size, self.seed, self.aug = data, size, seed, aug

    def __len__(self) -> int:
        return len(self.data)

    def batch(self, indices: np.ndarray, epoch: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, S, S, 3) uint8 crops, (n, 15, 2) coords, (n, 15) visible."""
        crops, coords, vis = [], [], []
        for i in indices:
            rng = np.random.default_rng([self.seed, epoch, int(i)])
            c, k, v = make_crop(read_image(self.data.files[i]), self.data.keypoints_px[i], self.data.visible[i],
                                self.size, rng, self.aug)  # fmt: skip
            crops.append(c)
            coords.append(k)
            vis.append(v)
        return np.stack(crops), np.stack(coords), np.stack(vis)
