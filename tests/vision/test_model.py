"""PoseNet shapes, the shape check, and soft-argmax decoding."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pose2robot.vision.model import PoseNet, PoseNetConfig, soft_argmax


@pytest.fixture(scope="module")
def model() -> PoseNet:
    torch.manual_seed(0)
    return PoseNet().eval()


def test_output_shapes(model: PoseNet) -> None:
    out = model(torch.rand(2, 3, 128, 128))
    assert out.heatmap_logits.shape == (2, 15, 32, 32)
    assert out.coords_2d.shape == (2, 15, 2)
    assert out.joints_3d.shape == (2, 15, 3)
    assert out.confidence_logits.shape == (2, 15)
    assert out.person_logit.shape == (2,)
    assert torch.all((out.coords_2d > 0) & (out.coords_2d < 1))


@pytest.mark.parametrize("shape", [(1, 3, 64, 64), (1, 1, 128, 128), (3, 128, 128), (1, 128, 128, 3)])
def test_forward_rejects_wrong_shapes(model: PoseNet, shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="expects"):
        model(torch.rand(*shape))


def test_config_validation() -> None:
    with pytest.raises(ValueError):
        PoseNetConfig(input_size=100)


@pytest.mark.parametrize("peak", [(3, 7), (0, 0), (31, 12), (16, 16)])
def test_soft_argmax_finds_a_sharp_peak(peak: tuple[int, int]) -> None:
    """A dominant logit at cell (x, y) decodes to that cell's centre ((i + 0.5) / M)."""
    logits = torch.full((1, 1, 32, 32), -50.0)
    logits[0, 0, peak[1], peak[0]] = 50.0
    _, coords = soft_argmax(logits)
    np.testing.assert_allclose(coords[0, 0].numpy(), (np.array(peak) + 0.5) / 32, atol=1e-6)


def test_soft_argmax_of_symmetric_blob_is_its_centre() -> None:
    """Two equal peaks decode to their midpoint (the expectation, not the arg max)."""
    logits = torch.full((1, 1, 16, 16), -50.0)
    logits[0, 0, 4, 2] = logits[0, 0, 4, 10] = 10.0
    prob, coords = soft_argmax(logits)
    np.testing.assert_allclose(coords[0, 0].numpy(), [(6 + 0.5) / 16, (4 + 0.5) / 16], atol=1e-5)
    np.testing.assert_allclose(prob.sum(dim=(2, 3)).numpy(), 1.0, atol=1e-6)


def test_3d_joints_integrate_location_maps() -> None:
    """joints_3d is the heatmap-weighted mean of the location maps: constant maps give that constant."""
    model = PoseNet().eval()
    with torch.no_grad():
        model.location_head.weight.zero_()
        model.location_head.bias.copy_(torch.arange(45, dtype=torch.float32))
        out = model(torch.rand(1, 3, 128, 128))
    np.testing.assert_allclose(out.joints_3d[0].numpy(), np.arange(45).reshape(15, 3), atol=1e-4)
