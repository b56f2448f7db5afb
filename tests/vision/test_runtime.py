"""The torch adapter: the traced and frozen runner answers what the eager network answers."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pose2robot.vision.model import PoseNetConfig
from pose2robot.vision.runtime import PoseNetRunner

from .conftest import trained_like


@pytest.mark.parametrize(
    "config", [PoseNetConfig(), PoseNetConfig(expand=6, blocks=(2, 3, 3, 4)), PoseNetConfig(input_size=96)]
)
def test_frozen_runner_equals_eager(config: PoseNetConfig) -> None:
    net = trained_like(config)  # non-trivial BatchNorm (freezing folds it)
    s = config.input_size
    crops = np.random.default_rng(0).integers(0, 256, (2, s, s, 3), dtype=np.uint8)
    with torch.no_grad():
        o = net(torch.from_numpy(crops).permute(0, 3, 1, 2).contiguous().float() / 255.0)
    got = PoseNetRunner(net, threads=1).run(crops)
    np.testing.assert_allclose(got.coords, o.coords_2d.numpy(), atol=1e-4)
    np.testing.assert_allclose(got.joints_3d, o.joints_3d.numpy(), atol=1e-4)
    np.testing.assert_allclose(got.confidence, torch.sigmoid(o.confidence_logits).numpy(), atol=1e-4)
    np.testing.assert_allclose(got.person, torch.sigmoid(o.person_logit).numpy(), atol=1e-4)
