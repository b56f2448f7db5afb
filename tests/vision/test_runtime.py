"""The torch adapter: the traced and frozen runner answers what the eager network answers."""

from __future__ import annotations

from dataclasses import asdict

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


def test_frozen_lifter_equals_eager() -> None:
    from pose2robot.vision.lifter import Lifter, LifterConfig, normalise_2d
    from pose2robot.vision.runtime import LifterRunner

    torch.manual_seed(0)
    lifter = Lifter(LifterConfig(width=64)).eval()
    state = {"model": lifter.state_dict(), "model_config": asdict(lifter.config)}
    kp = np.random.default_rng(1).uniform(0, 200, (15, 2))
    with torch.no_grad():
        eager = lifter(torch.from_numpy(normalise_2d(kp)[None].astype(np.float32)))[0].numpy()
    np.testing.assert_allclose(LifterRunner(state).run(kp), eager, atol=1e-5)
    np.testing.assert_allclose(LifterRunner(state, freeze=False).run(kp), eager, atol=1e-6)
