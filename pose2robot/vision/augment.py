"""Training samples: augmented person crops (tight and wide-context) and person-free negative crops.

A *positive* crop is a square around the labelled person: side = ``scale x`` person size (max of the
keypoint box width/height) with ``scale`` drawn from the tight range (what the estimator's second pass sees)
or the context range (what its first, whole-image pass sees), centre jitter, in-plane rotation, horizontal
flip with left/right joint swap, colour jitter, blur and noise. 3D labels follow the in-plane rotation
(a rotation about the camera's optical axis) and the flip (``x -> -x`` plus the swap).

A *whole-image* sample (``p_whole``) is what the estimator's first pass sees: the whole image letterboxed
into the square, with a little scale/shift jitter.

A *negative* crop has no person: a background square of an image that lies clear of the person's box, or
a procedural image (flat colour, gradient, noise, random shapes). Its joint labels are masked out.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pose2robot.twins.human.joints import MIRROR_INDEX
from pose2robot.vision.cache import ImageBank
from pose2robot.vision.geometry import apply_affine, crop_transform, person_box, to_normalised, warp

#: Joint permutation of a mirrored image: label j of the flipped crop is label SWAP[j] of the original.
SWAP = MIRROR_INDEX


@dataclass(frozen=True)
class AugmentConfig:
    input_size: int = 128
    tight_scale: tuple[float, float] = (1.1, 1.6)
    context_scale: tuple[float, float] = (1.6, 5.0)
    p_context: float = 0.5
    p_whole: float = 0.0  # of the positives: the whole image letterboxed (the find pass's input)
    p_negative: float = 0.1
    centre_jitter: float = 0.12  # fraction of the person size
    p_rotate: float = 0.6
    max_rotation_deg: float = 35.0
    p_flip: float = 0.5


#: Augmentation presets of the estimator's two passes (``pose2robot train --role``): ``both`` trains one
#: network for both passes; ``find`` only the first pass's inputs (whole images and wide context);
#: ``refine`` only person crops, with the centre/scale jitter of a first pass's imperfect boxes.
ROLES: dict[str, dict] = {
    "both": {},
    "find": {"p_context": 1.0, "p_whole": 0.5, "p_negative": 0.15},
    "refine": {"p_context": 0.0, "tight_scale": (1.1, 2.2), "centre_jitter": 0.2, "p_negative": 0.05},
}


def role_config(role: str, input_size: int = 128) -> AugmentConfig:
    """The :class:`AugmentConfig` of a ``role`` (see :data:`ROLES`)."""
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r}; valid: {', '.join(ROLES)}")
    return AugmentConfig(input_size=input_size, **ROLES[role])


@dataclass(frozen=True)
class Sample:
    """One crop and its labels; coordinates in normalised crop units."""

    image: np.ndarray  # (S, S, 3) uint8 RGB
    coords: np.ndarray  # (15, 2)
    visible: np.ndarray  # (15,) bool: labelled, visible and inside the crop
    joints_3d: np.ndarray  # (15, 3) (zeros when unlabelled)
    has_3d: bool
    person: bool


def colour_jitter(rng: np.random.Generator, image: np.ndarray) -> np.ndarray:
    """Brightness, contrast, saturation, occasional grey, blur and sensor noise on a uint8 RGB crop."""
    img: np.ndarray = image.astype(np.float32)
    if rng.random() < 0.8:
        grey = img.mean(axis=2, keepdims=True)
        sat = 0.0 if rng.random() < 0.1 else rng.uniform(0.6, 1.4)
        img = grey + sat * (img - grey)
        img = (img - img.mean()) * rng.uniform(0.7, 1.3) + img.mean() * rng.uniform(0.7, 1.3)
        img = img * rng.uniform(0.9, 1.1, size=3).astype(np.float32)
    if rng.random() < 0.15:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.5))
    if rng.random() < 0.2:
        img = img + rng.normal(0.0, rng.uniform(2, 8), img.shape).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)


def positive_sample(
    rng: np.random.Generator,
    cfg: AugmentConfig,
    image: np.ndarray,
    keypoints_px: np.ndarray,
    visible: np.ndarray,
    joints_3d: np.ndarray | None = None,
) -> Sample:
    """Augmented crop around the person labelled by ``keypoints_px`` (15, 2) / ``visible`` (15,)."""
    box = person_box(keypoints_px, visible)
    if rng.random() < cfg.p_whole:
        h, w = image.shape[:2]
        side = max(h, w) * rng.uniform(0.85, 1.15)
        centre = np.array([(w - 1) / 2.0, (h - 1) / 2.0]) + rng.uniform(-0.08, 0.08, 2) * side
    else:
        lo, hi = cfg.context_scale if rng.random() < cfg.p_context else cfg.tight_scale
        side = box.size_px * np.exp(rng.uniform(np.log(lo), np.log(hi)))
        centre = box.centre_px + rng.uniform(-1, 1, 2) * cfg.centre_jitter * box.size_px
    rot = rng.uniform(-1, 1) * cfg.max_rotation_deg if rng.random() < cfg.p_rotate else 0.0
    flip = bool(rng.random() < cfg.p_flip)
    s = cfg.input_size
    affine = crop_transform(centre, side, s, rot, flip)
    crop = colour_jitter(rng, warp(np.ascontiguousarray(image), affine, s))
    coords = to_normalised(apply_affine(affine, keypoints_px), s)
    vis = visible.astype(bool).copy()
    j3 = np.zeros((15, 3), np.float32) if joints_3d is None else joints_3d.astype(np.float32).copy()
    if joints_3d is not None:
        t = np.deg2rad(rot)  # image rotation by +rot (counter-clockwise on screen, y down) about the axis
        c, sn = np.cos(t), np.sin(t)
        x, y = j3[:, 0].copy(), j3[:, 1].copy()
        j3[:, 0], j3[:, 1] = c * x + sn * y, -sn * x + c * y
        if flip:
            j3[:, 0] *= -1.0
    if flip:
        coords, vis, j3 = coords[SWAP], vis[SWAP], j3[SWAP]
    inside = np.all((coords > 0.0) & (coords < 1.0), axis=1)
    return Sample(crop, coords.astype(np.float32), vis & inside, j3, joints_3d is not None, True)


def background_crop(
    rng: np.random.Generator, image: np.ndarray, keypoints_px: np.ndarray, size: int, tries: int = 8
) -> np.ndarray | None:
    """A square of ``image`` clear of the person's box (plus a margin), resized to ``size``.

    None when no such square was found in ``tries`` draws.
    """
    box = person_box(keypoints_px)
    half = 0.5 * box.size_px * 1.25
    lo, hi = box.centre_px - half, box.centre_px + half
    h, w = image.shape[:2]
    for _ in range(tries):
        side = rng.uniform(0.15, 0.6) * min(h, w)
        x0, y0 = rng.uniform(0, w - side), rng.uniform(0, h - side)
        if x0 + side < lo[0] or x0 > hi[0] or y0 + side < lo[1] or y0 > hi[1]:
            affine = crop_transform(np.array([x0 + side / 2, y0 + side / 2]), side, size, 0.0, rng.random() < 0.5)
            crop = warp(np.ascontiguousarray(image), affine, size)
            if crop.std() > 3.0:  # not just letterbox bars
                return crop
    return None


def procedural_negative(rng: np.random.Generator, size: int) -> np.ndarray:
    """A person-free image: flat colour, gradient, smooth noise or random shapes, uint8 RGB."""
    kind = rng.integers(4)
    base = rng.uniform(0, 255, 3)
    img: np.ndarray
    if kind == 0:
        img = np.broadcast_to(base, (size, size, 3)).copy()
    elif kind == 1:
        t = np.linspace(0, 1, size)[:, None, None]
        img = base + (rng.uniform(0, 255, 3) - base) * (t if rng.random() < 0.5 else t.transpose(1, 0, 2))
        img = np.broadcast_to(img, (size, size, 3)).copy()
    elif kind == 2:
        cells = int(rng.integers(2, 24))
        img = cv2.resize(rng.uniform(0, 255, (cells, cells, 3)).astype(np.float32), (size, size))
    else:
        img = np.broadcast_to(base, (size, size, 3)).astype(np.float32).copy()
        for _ in range(int(rng.integers(1, 8))):
            p1, p2 = rng.integers(0, size, 2), rng.integers(0, size, 2)
            colour = tuple(float(v) for v in rng.uniform(0, 255, 3))
            if rng.random() < 0.5:
                cv2.rectangle(img, tuple(map(int, p1)), tuple(map(int, p2)), colour, -1)
            else:
                cv2.line(img, tuple(map(int, p1)), tuple(map(int, p2)), colour, int(rng.integers(1, 10)))
    return np.clip(img, 0, 255).astype(np.uint8)


def negative_sample(rng: np.random.Generator, cfg: AugmentConfig, bank: ImageBank, index: np.ndarray) -> Sample:
    """A person-free crop: background of a random bank image when one has room, else procedural."""
    crop = None
    if rng.random() < 0.7:
        i = int(rng.choice(index))
        crop = background_crop(rng, bank.images[i], bank.keypoints_px[i], cfg.input_size)
    if crop is None:
        crop = procedural_negative(rng, cfg.input_size)
    crop = colour_jitter(rng, crop)
    z2, z3 = np.full((15, 2), 0.5, np.float32), np.zeros((15, 3), np.float32)
    return Sample(crop, z2, np.zeros(15, bool), z3, False, False)


def draw(rng: np.random.Generator, cfg: AugmentConfig, bank: ImageBank, index: np.ndarray) -> Sample:
    """One training sample from ``bank`` restricted to ``index``: negative with p_negative, else positive."""
    if rng.random() < cfg.p_negative:
        return negative_sample(rng, cfg, bank, index)
    i = int(rng.choice(index))
    j3 = None if bank.joints_3d is None else bank.joints_3d[i]
    return positive_sample(rng, cfg, bank.images[i], bank.keypoints_px[i], bank.visible[i], j3)
