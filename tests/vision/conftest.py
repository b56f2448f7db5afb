"""Fixtures of the vision tests: a tiny LSPET-format folder of drawn stick figures; a PoseNet with
trained-looking BatchNorm."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from pose2robot.twins.human.joints import PARENT
from pose2robot.vision.model import PoseNet, PoseNetConfig
from pose2robot.vision.training.lspet import LSPET_ORDER


def trained_like(config: PoseNetConfig | None = None, seed: int = 0) -> PoseNet:
    """A PoseNet with non-trivial BatchNorm statistics and scales (as after training; freezing and growing
    must carry them), in eval mode."""
    torch.manual_seed(seed)
    net = PoseNet(config)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
    return net.eval()


def draw_stick_figure(rng: np.random.Generator, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """A random-colour stick figure on noise: (H, W, 3) uint8 RGB and its (15, 2) joints."""
    centre = np.array([w / 2, h / 2]) + rng.uniform(-0.1, 0.1, 2) * [w, h]
    size = 0.6 * min(h, w)
    joints = centre + size * np.array([
        [0, 0.05], [0, -0.3], [0, -0.5], [0.12, -0.28], [0.2, -0.1], [0.25, 0.05], [-0.12, -0.28],
        [-0.2, -0.1], [-0.25, 0.05], [0.08, 0.05], [0.1, 0.28], [0.1, 0.5], [-0.08, 0.05], [-0.1, 0.28],
        [-0.1, 0.5],
    ]) + rng.normal(0, 2, (15, 2))  # fmt: skip
    img = rng.integers(0, 80, (h, w, 3), dtype=np.uint8)
    colour = tuple(int(c) for c in rng.integers(150, 255, 3))
    for j, p in PARENT.items():
        if p is not None:
            cv2.line(img, tuple(map(int, joints[p])), tuple(map(int, joints[j])), colour, 4)
    return img, joints


@pytest.fixture(scope="session")
def tiny_lspet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An LSPET-format folder (annotations.json + images/) with 10 stick-figure images."""
    root = tmp_path_factory.mktemp("lspet")
    (root / "images").mkdir()
    rng = np.random.default_rng(0)
    records = []
    for i in range(10):
        img, joints = draw_stick_figure(rng, int(rng.integers(120, 200)), int(rng.integers(120, 200)))
        name = f"images/im{i + 1:05d}.jpg"
        cv2.imwrite(str(root / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        kp14 = [joints[j].tolist() for j in LSPET_ORDER]
        records.append({"file": name, "lspet_index_1based": i + 1, "keypoints_xy": kp14, "visible": [1] * 14})
    (root / "annotations.json").write_text(json.dumps({"joint_names": [], "images": records}))
    return root
