"""LSPET (Johnson & Everingham, CVPR 2011) annotations mapped to the project's 15 joints.

LSPET labels 14 joints (right ankle, right knee, right hip, left hip, left knee, left ankle, right wrist,
right elbow, right shoulder, left shoulder, left elbow, left wrist, neck, head top; the person's own
left/right). Ours adds ``pelvis`` = midpoint of the two hips, visible only when both hips are.

Validation split (fixed, documented in docs/vision.md): the last 10 % of the images in annotation order
(``lspet_index_1based`` 6301..7000 of this 7,000-image copy); the rest is training data.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.human.joints import HumanJoint as J

#: LSPET's joint order, as HumanJoint.
LSPET_ORDER: tuple[J, ...] = (
    J.RIGHT_ANKLE, J.RIGHT_KNEE, J.RIGHT_HIP, J.LEFT_HIP, J.LEFT_KNEE, J.LEFT_ANKLE,
    J.RIGHT_WRIST, J.RIGHT_ELBOW, J.RIGHT_SHOULDER, J.LEFT_SHOULDER, J.LEFT_ELBOW, J.LEFT_WRIST,
    J.NECK, J.HEAD,
)  # fmt: skip
VALIDATION_FRACTION = 0.1


@dataclass(frozen=True)
class LspetSet:
    """N annotated images: ``files`` (N,), ``keypoints_px`` (N, 15, 2) x, y, ``visible`` (N, 15) bool."""

    files: tuple[Path, ...]
    keypoints_px: np.ndarray
    visible: np.ndarray

    def __len__(self) -> int:
        return len(self.files)

    def subset(self, index: np.ndarray) -> LspetSet:
        return LspetSet(tuple(self.files[i] for i in index), self.keypoints_px[index], self.visible[index])


def to_ours(keypoints_14: np.ndarray, visible_14: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 14, 2) LSPET keypoints and (..., 14) flags -> (..., 15, 2) and (..., 15) in HumanJoint order."""
    kp = np.zeros(keypoints_14.shape[:-2] + (15, 2), dtype=np.float32)
    vis = np.zeros(visible_14.shape[:-1] + (15,), dtype=bool)
    for i, joint in enumerate(LSPET_ORDER):
        kp[..., joint, :] = keypoints_14[..., i, :]
        vis[..., joint] = visible_14[..., i] > 0
    kp[..., J.PELVIS, :] = 0.5 * (kp[..., J.LEFT_HIP, :] + kp[..., J.RIGHT_HIP, :])
    vis[..., J.PELVIS] = vis[..., J.LEFT_HIP] & vis[..., J.RIGHT_HIP]
    return kp, vis


def load_lspet(root: Path | str) -> LspetSet:
    """Read ``root/annotations.json`` (the LSPET layout described in the data README); paths are made absolute."""
    root = Path(root)
    ann_path = root / "annotations.json"
    if not ann_path.is_file():
        raise InvalidInput(f"{ann_path} not found: --lspet must be a folder with annotations.json and images/")
    records = json.loads(ann_path.read_text())["images"]
    records.sort(key=lambda r: r["lspet_index_1based"])
    kp14 = np.array([r["keypoints_xy"] for r in records], dtype=np.float32)
    vis14 = np.array([r["visible"] for r in records], dtype=np.int8)
    if kp14.shape[1:] != (14, 2) or vis14.shape[1:] != (14,):
        raise InvalidInput(f"{ann_path}: expected 14 keypoints per image, got shape {kp14.shape}")
    kp, vis = to_ours(kp14, vis14)
    return LspetSet(tuple(root / r["file"] for r in records), kp, vis)


def split_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic (train, validation) index arrays: validation = the last 10 % in annotation order."""
    n_val = int(round(n * VALIDATION_FRACTION))
    return np.arange(n - n_val), np.arange(n - n_val, n)
