"""The torch adapter: the traced and frozen runner answers what the eager network answers."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pose2robot.vision.model import PoseNet, PoseNetConfig
from pose2robot.vision.runtime import PoseNetRunner


@pytest.mark.parametrize(
    "config", [PoseNetConfig(), PoseNetConfig(expand=6, blocks=(2, 3, 3, 4)), PoseNetConfig(input_size=96)]
)
def test_frozen_runner_equals_eager(config: PoseNetConfig) -> None:
    torch.manual_seed(0)
    net = PoseNet(config)
    with torch.no_grad():  # non-trivial BatchNorm statistics, as after training (freezing folds them)
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-0.3, 0.3)
                m.running_var.uniform_(0.5, 2.0)
                m.weight.uniform_(0.5, 1.5)
    net.eval()
    s = config.input_size
    crops = np.random.default_rng(0).integers(0, 256, (2, s, s, 3), dtype=np.uint8)
    with torch.no_grad():
        o = net(torch.from_numpy(crops).permute(0, 3, 1, 2).contiguous().float() / 255.0)
    got = PoseNetRunner(net, threads=1).run(crops)
    np.testing.assert_allclose(got.coords, o.coords_2d.numpy(), atol=1e-4)
    np.testing.assert_allclose(got.joints_3d, o.joints_3d.numpy(), atol=1e-4)
    np.testing.assert_allclose(got.confidence, torch.sigmoid(o.confidence_logits).numpy(), atol=1e-4)
    np.testing.assert_allclose(got.person, torch.sigmoid(o.person_logit).numpy(), atol=1e-4)
