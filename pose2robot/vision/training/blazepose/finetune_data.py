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
from pathlib import Path

import cv2
import numpy as np

from pose2robot.twins.human.joints import MIRROR_INDEX as SWAP
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.blazepose.landmarks import upright_rotation_deg
from pose2robot.vision.geometry import apply_affine, crop_transform, to_normalised, warp_downscale
from pose2robot.vision.image_io import read_image
from pose2robot.vision.training.lspet import LspetSet


@dataclass(frozen=True)
class CropAugment:
    scale_range: tuple[float, float] = (1.3, 2.1)
    shift: float = 0.06
    rotation_sigma_deg: float = 15.0
    p_axis_aligned: float = 0.15
    p_flip: float = 0.5
    colour: float = 0.2
    #: With a photo's detector ROI (:class:`DetectorRois`): the share of its samples cropped as the shipped
    #: estimator crops it (the detector's ROI, jittered by ``roi_scale_range`` x side, ``roi_shift`` x side
    #: and ``roi_rotation_sigma_deg``) instead of from its labels.
    p_detector: float = 0.7
    roi_scale_range: tuple[float, float] = (0.9, 1.15)
    roi_shift: float = 0.03
    roi_rotation_sigma_deg: float = 5.0


class DetectorRois:
    """The shipped person detector's ROI per photo (``scripts/detector_rois.py``: an ``.npz`` with ``rois``
    (n, 4) = centre x, y, side px, rotation deg, NaN where nobody was detected or the chosen detection is not
    the labelled person), so that fine-tuning sees the crops the estimator makes."""

    def __init__(self, rois: np.ndarray) -> None:
        self.rois = np.asarray(rois, np.float64)
        if self.rois.ndim != 2 or self.rois.shape[1] != 4:
            raise ValueError(f"detector ROIs must be (n, 4) centre x, y, side, rotation; got {self.rois.shape}")

    @classmethod
    def load(cls, path: Path) -> DetectorRois:
        with np.load(path) as z:
            return cls(z["rois"])

    def get(self, i: int) -> np.ndarray | None:
        roi = self.rois[i]
        return None if not np.all(np.isfinite(roi)) else roi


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


def _crop_params(
    kp: np.ndarray,
    vis: np.ndarray,
    rng: np.random.Generator,
    aug: CropAugment | None,
    roi: np.ndarray | None = None,
) -> tuple[np.ndarray, float, float, bool]:
    """(centre px, side px, rotation deg, flip) of one sample's crop (the module docstring's rule; ``roi``:
    the photo's detector ROI, used for ``aug.p_detector`` of the samples)."""
    centre, radius, rot = crop_geometry(kp, vis)
    if aug is None:
        return centre, 2.0 * radius * float(np.mean(CropAugment().scale_range)), rot, False
    if roi is not None and rng.random() < aug.p_detector:
        side = float(roi[2]) * float(rng.uniform(*aug.roi_scale_range))
        centre = roi[:2] + rng.normal(0.0, aug.roi_shift * side, 2)
        rot = float(roi[3]) + float(rng.normal(0.0, aug.roi_rotation_sigma_deg))
        return centre, side, rot, bool(rng.random() < aug.p_flip)
    side = 2.0 * radius * float(rng.uniform(*aug.scale_range))
    centre = centre + rng.normal(0.0, aug.shift * side, 2)
    rot = 0.0 if rng.random() < aug.p_axis_aligned else rot + float(rng.normal(0.0, aug.rotation_sigma_deg))
    return centre, side, rot, bool(rng.random() < aug.p_flip)


def make_crop(
    rgb: np.ndarray,
    kp: np.ndarray,
    vis: np.ndarray,
    size: int,
    rng: np.random.Generator,
    aug: CropAugment | None,
    roi: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(crop (S, S, 3) uint8, coords (15, 2) normalised, visible (15,)) of one labelled photo; ``aug`` None:
    the plain crop at the middle of the scale range; ``roi``: the photo's detector ROI (:class:`DetectorRois`)."""
    crop, coords, visible, _, _ = _make_crop(rgb, kp, vis, size, rng, aug, roi)
    return crop, coords, visible


def _make_crop(
    rgb: np.ndarray,
    kp: np.ndarray,
    vis: np.ndarray,
    size: int,
    rng: np.random.Generator,
    aug: CropAugment | None,
    roi: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
    centre, side, rot, flip = _crop_params(kp, vis, rng, aug, roi)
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
    return crop, coords, visible & inside, rot, flip


def joints_in_crop_axes(joints_camera_m: np.ndarray, rotation_deg: float, flip: bool) -> np.ndarray:
    """(15, 3) camera-frame joints (m) -> the crop's world axes, hip-centred, as the network's 3D head predicts
    them: the inverse of :func:`~.landmarks.rotate_world_to_camera`, then mirrored (x and left/right) for
    a flipped crop."""
    j = np.asarray(joints_camera_m, np.float64)
    j = j - 0.5 * (j[J.LEFT_HIP] + j[J.RIGHT_HIP])
    t = np.radians(rotation_deg)
    rot = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])  # image -> crop (crop_transform)
    j[:, :2] = j[:, :2] @ rot.T
    if flip:
        j[:, 0] = -j[:, 0]
        j = j[SWAP]
    return j.astype(np.float32)


class LspetCrops:
    """Indexable samples of ``data[index]`` for epoch ``epoch`` (see the module docstring)."""

    def __init__(
        self, data: LspetSet, size: int, seed: int, aug: CropAugment | None, rois: DetectorRois | None = None
    ) -> None:
        if rois is not None and len(rois.rois) != len(data):
            raise ValueError(f"{len(rois.rois)} detector ROIs for {len(data)} photos")
        self.data, self.size, self.seed, self.aug, self.rois = data, size, seed, aug, rois

    def __len__(self) -> int:
        return len(self.data)

    def batch(self, indices: np.ndarray, epoch: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, S, S, 3) uint8 crops, (n, 15, 2) coords, (n, 15) visible."""
        crops, coords, vis = [], [], []
        for i in indices:
            rng = np.random.default_rng([self.seed, epoch, int(i)])
            roi = None if self.rois is None else self.rois.get(int(i))
            c, k, v = make_crop(read_image(self.data.files[i]), self.data.keypoints_px[i], self.data.visible[i],
                                self.size, rng, self.aug, roi)  # fmt: skip
            crops.append(c)
            coords.append(k)
            vis.append(v)
        return np.stack(crops), np.stack(coords), np.stack(vis)


class RenderCrops:
    """Samples of synthetic renders (``synth_train_*.npz`` shards from ``scripts/make_synth.py``, held in
    memory) cropped and augmented as the photos are, with their exact 3D joints in the crop's axes."""

    def __init__(self, synth_dir: Path, size: int, seed: int, aug: CropAugment | None) -> None:
        files = sorted(Path(synth_dir).glob("synth_train_*.npz"))
        if not files:
            raise FileNotFoundError(f"no synth_train_*.npz render shards in {synth_dir} (scripts/make_synth.py)")
        parts: dict[str, list[np.ndarray]] = {"images": [], "kp2d": [], "kp3d_cam": [], "vis": []}
        for f in files:
            with np.load(f) as z:
                for k, v in parts.items():
                    v.append(z[k])
        self.images, self.kp2d, self.kp3d, vis = (
            np.concatenate(parts[k]) for k in ("images", "kp2d", "kp3d_cam", "vis")
        )
        self.visible = vis.astype(bool)
        self.size, self.seed, self.aug = size, seed, aug

    def __len__(self) -> int:
        return len(self.images)

    def batch(self, indices: np.ndarray, key: tuple[int, ...]) -> tuple[np.ndarray, ...]:
        """(n, S, S, 3) uint8 crops, (n, 15, 2) coords, (n, 15) visible, (n, 15, 3) joints (m, crop axes);
        sample ``i`` drawn from the seed ``[seed, *key, i]``."""
        crops, coords, vis, joints = [], [], [], []
        for i in indices:
            rng = np.random.default_rng([self.seed, *key, int(i)])
            c, k, v, rot, flip = _make_crop(self.images[i], self.kp2d[i].astype(np.float64), self.visible[i],
                                            self.size, rng, self.aug)  # fmt: skip
            crops.append(c)
            coords.append(k)
            vis.append(v)
            joints.append(joints_in_crop_axes(self.kp3d[i], rot, flip))
        return np.stack(crops), np.stack(coords), np.stack(vis), np.stack(joints)
