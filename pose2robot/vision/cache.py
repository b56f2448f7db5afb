"""Pre-decoded training images: every LSPET photo letterboxed once into a square uint8 array on disk.

Decoding JPEGs during training would starve the single training core; instead ``build_lspet_cache`` writes

* ``lspet_<S>.npy``: (N, S, S, 3) uint8 RGB, each image letterboxed (aspect kept, grey bars), memory-mapped
  when read back;
* ``lspet_<S>_labels.npz``: ``keypoints_px`` (N, 15, 2) in cache pixels, ``visible`` (N, 15), ``index`` (N,)
  into the annotation order, ``scale`` (N,) cache pixels per source pixel.

The cache is derived data (git-ignored under runs/); it is rebuilt when missing or when its size differs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from pose2robot.vision.geometry import apply_affine, letterbox_transform, warp_downscale
from pose2robot.vision.training.lspet import load_lspet

log = logging.getLogger(__name__)
CACHE_SIZE = 256


@dataclass(frozen=True)
class ImageBank:
    """Training images with 2D (and optionally 3D) labels, all arrays indexed by sample.

    ``images`` (N, S, S, 3) uint8 RGB; ``keypoints_px`` (N, 15, 2); ``visible`` (N, 15) bool;
    ``joints_3d`` (N, 15, 3) root-relative camera-frame nominal-stature metres or None (2D-only source).
    """

    name: str
    images: np.ndarray
    keypoints_px: np.ndarray
    visible: np.ndarray
    joints_3d: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.images)

    def subset(self, index: np.ndarray) -> ImageBank:
        j3 = None if self.joints_3d is None else self.joints_3d[index]
        return ImageBank(self.name, self.images[index], self.keypoints_px[index], self.visible[index], j3)


def _paths(cache_dir: Path, size: int) -> tuple[Path, Path]:
    return cache_dir / f"lspet_{size}.npy", cache_dir / f"lspet_{size}_labels.npz"


def build_lspet_cache(lspet_dir: Path | str, cache_dir: Path | str, size: int = CACHE_SIZE) -> None:
    """Decode and letterbox every LSPET image into the cache (about 1.4 GB at S = 256)."""
    data = load_lspet(lspet_dir)
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    img_path, lab_path = _paths(cache_dir, size)
    tmp = img_path.with_suffix(".tmp.npy")
    images = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.uint8, shape=(len(data), size, size, 3))
    kps = np.zeros((len(data), 15, 2), np.float32)
    scale = np.zeros(len(data), np.float32)
    for i, path in enumerate(tqdm(data.files, desc="cache LSPET", unit="img")):
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"cannot decode {path}")
        affine = letterbox_transform(bgr.shape[0], bgr.shape[1], size)
        images[i] = cv2.cvtColor(warp_downscale(bgr, affine, size), cv2.COLOR_BGR2RGB)
        kps[i] = apply_affine(affine, data.keypoints_px[i])
        scale[i] = affine[0, 0]
    images.flush()
    del images
    tmp.replace(img_path)
    np.savez(lab_path, keypoints_px=kps, visible=data.visible, index=np.arange(len(data)), scale=scale)
    log.info("wrote %s (%d images)", img_path, len(data))


def load_lspet_cache(lspet_dir: Path | str, cache_dir: Path | str, size: int = CACHE_SIZE) -> ImageBank:
    """The cached LSPET bank (building it first if needed); images are memory-mapped."""
    img_path, lab_path = _paths(Path(cache_dir), size)
    if not (img_path.is_file() and lab_path.is_file()):
        build_lspet_cache(lspet_dir, cache_dir, size)
    labels = np.load(lab_path)
    images = np.load(img_path, mmap_mode="r")
    return ImageBank("lspet", images, labels["keypoints_px"], labels["visible"].astype(bool))
