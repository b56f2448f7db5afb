"""Synthetic shards (scripts/make_synth.py, :mod:`pose2robot.vision.synth`) as training / held-out banks.

Shards ``synth_train_*.npz`` become the training bank, ``synth_val_*.npz`` (renders of held-out mocap
takes) the held-out bank. Labels: ``kp2d`` -> keypoints; ``vis >= 1`` (inside the image, visible or hidden:
synthetic labels are exact even when occluded) -> 2D supervision; ``kp3d_cam`` -> root-relative,
nominal-stature camera-frame joints (:func:`pose2robot.vision.skeleton3d.normalise_root_relative`).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.vision.cache import ImageBank
from pose2robot.vision.skeleton3d import normalise_root_relative

log = logging.getLogger(__name__)


def load_shards(paths: list[Path], name: str) -> ImageBank:
    """Concatenate shard files into one bank (images kept as uint8)."""
    images, kps, vis, j3 = [], [], [], []
    for p in paths:
        with np.load(p) as z:
            images.append(z["images"])
            kps.append(z["kp2d"].astype(np.float32))
            vis.append(z["vis"] >= 1)
            j3.append(normalise_root_relative(z["kp3d_cam"].astype(np.float64)).astype(np.float32))
    if not images:
        return ImageBank(name, np.zeros((0, 8, 8, 3), np.uint8), np.zeros((0, 15, 2), np.float32),
                         np.zeros((0, 15), bool), np.zeros((0, 15, 3), np.float32))  # fmt: skip
    return ImageBank(name, np.concatenate(images), np.concatenate(kps), np.concatenate(vis), np.concatenate(j3))


def load_synth_banks(folder: Path | str) -> tuple[ImageBank, ImageBank]:
    """(train, held-out) banks from ``folder/synth_train_*.npz`` and ``folder/synth_val_*.npz``."""
    folder = Path(folder)
    train = sorted(folder.glob("synth_train_*.npz"))
    val = sorted(folder.glob("synth_val_*.npz"))
    if not train and not val:
        raise InvalidInput(f"{folder}: no synth_train_*.npz / synth_val_*.npz shards (scripts/make_synth.py)")
    log.info("synthetic shards: %d train, %d held-out files in %s", len(train), len(val), folder)
    return load_shards(train, "synth"), load_shards(val, "synth_val")
