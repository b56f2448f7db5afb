"""The BlazePose estimate path without the wheel: landmark mapping, ROI geometry, head initialisation,
the crop <-> image round trip of the estimator, and the weights files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.blazepose.estimator import BlazePoseEstimator
from pose2robot.vision.blazepose.heads import skeleton_from_import
from pose2robot.vision.blazepose.landmarks import (
    TO_OURS,
    roi_from_joints,
    rotate_world_to_camera,
    to_ours,
    upright_rotation_deg,
    visibility_to_ours,
)
from pose2robot.vision.blazepose.network import BlazePoseGhum
from pose2robot.vision.blazepose.weights import export_skeleton, load_skeleton, skeleton_state
from pose2robot.vision.geometry import crop_transform
from pose2robot.vision.mediapipe_backend import landmarks_to_ours
from pose2robot.vision.runtime import CropPrediction


def _random_net(seed: int = 0) -> BlazePoseGhum:
    torch.manual_seed(seed)
    net = BlazePoseGhum()
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(0.5)
    return net.eval()


def test_linear_map_equals_the_mediapipe_rule() -> None:
    pts = np.random.default_rng(0).normal(size=(39, 2))
    np.testing.assert_allclose(to_ours(pts), landmarks_to_ours(pts[:33]), atol=1e-12)
    np.testing.assert_allclose(TO_OURS.sum(axis=1), 1.0)  # affine: translation-equivariant
    logits = np.full(39, 5.0)
    logits[23] = -5.0  # left hip unseen -> pelvis and left hip low, the rest high
    conf = visibility_to_ours(logits)
    assert conf[J.LEFT_HIP] < 0.01 and conf[J.PELVIS] < 0.01 and conf[J.RIGHT_HIP] > 0.99


@pytest.mark.parametrize("angle", [0.0, 35.0, 90.0, 180.0, -120.0])
def test_upright_rotation_turns_the_body_axis_up(angle: float) -> None:
    t = np.radians(angle)
    v = np.array([np.sin(t), -np.cos(t)])  # hips -> neck, the body tilted by `angle`
    rot = upright_rotation_deg(np.zeros(2), v)
    lin = crop_transform(np.zeros(2), 1.0, 1, rot)[:, :2]
    up = lin @ v
    np.testing.assert_allclose(up / np.linalg.norm(up), [0.0, -1.0], atol=1e-9)
    world = np.array([[*up, 0.3]])  # a crop-axes vector back to image axes
    np.testing.assert_allclose(rotate_world_to_camera(world, rot)[0], [*v, 0.3], atol=1e-9)


def test_roi_from_joints() -> None:
    joints = np.zeros((15, 2))
    joints[J.LEFT_HIP], joints[J.RIGHT_HIP] = [110.0, 200.0], [90.0, 200.0]
    joints[J.NECK], joints[J.HEAD] = [100.0, 120.0], [100.0, 80.0]
    joints[J.LEFT_ANKLE] = [100.0, 330.0]
    for j in J:
        if not joints[j].any():
            joints[j] = [100.0, 200.0]
    roi = roi_from_joints(joints, scale=1.25)
    np.testing.assert_allclose(roi.centre_px, [100.0, 200.0])
    assert roi.side_px == pytest.approx(2 * 1.25 * 130.0) and roi.rotation_deg == pytest.approx(0.0)


def test_new_head_starts_as_the_linear_map_of_the_imported_heads() -> None:
    model = skeleton_from_import(_random_net())
    x = torch.rand(2, 3, 256, 256)
    with torch.no_grad():
        out = model(x, aux=True)
    assert out.aux is not None
    lm, world = out.aux.landmarks.numpy(), out.aux.world.numpy()
    np.testing.assert_allclose(out.coords.numpy(), to_ours(lm[..., :2]) / 256.0, atol=1e-5)
    np.testing.assert_allclose(out.joints_3d.numpy(), to_ours(world), atol=1e-4)
    np.testing.assert_allclose(out.person_logit.numpy(), out.aux.flag_logit.numpy(), atol=1e-5)


class _DotFinder:
    """Stands in for the network: reports every joint at the brightest pixel of the crop (a dot)."""

    input_size = 256

    def run(self, crops: np.ndarray) -> CropPrediction:
        s = crops.shape[1]
        flat = crops[0].astype(int).sum(-1)
        y, x = np.unravel_index(np.argmax(flat), flat.shape)
        coords = np.tile(((np.array([x, y]) + 0.5) / s)[None, None], (1, 15, 1))
        j3 = np.random.default_rng(0).normal(size=(1, 15, 3))
        return CropPrediction(coords, j3, np.ones((1, 15)), np.ones(1))

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def converted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bp") / "converted.pt"
    torch.save({"model": _random_net().state_dict(), "model_config": {"heatmaps": False}}, path)
    return path


def test_estimator_maps_crop_points_back_to_the_image(converted: Path) -> None:
    est = BlazePoseEstimator(converted, min_person_score=0.0, freeze=False)
    est._net.close()
    est._net = _DotFinder()  # type: ignore[assignment]
    rgb = np.full((300, 400, 3), 40, np.uint8)
    rgb[140:143, 250:253] = 255  # dot centred on (251, 141)
    for box in (None, (200.0, 60.0, 320.0, 260.0)):
        res = est.estimate(rgb, box=box)
        np.testing.assert_allclose(res.keypoints_2d_px, np.tile([251.0, 141.0], (15, 1)), atol=1.5)
    est.close()


def test_weights_roundtrip_and_errors(converted: Path, tmp_path: Path) -> None:
    model, size = load_skeleton(converted)
    assert size == 256
    ck = tmp_path / "last.pt"
    torch.save(skeleton_state(model, 256, epoch=3), ck)
    shipped = export_skeleton(ck, tmp_path / "bp.pt", note="test")
    assert all(v.dtype == torch.float16 for v in shipped["model"].values() if v.is_floating_point())
    again, _ = load_skeleton(tmp_path / "bp.pt")
    for k, v in again.state_dict().items():
        np.testing.assert_allclose(v.numpy(), model.state_dict()[k].numpy(), rtol=1e-3, atol=1e-4)
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(Pose2RobotError, match="cannot load"):
        load_skeleton(tmp_path / "junk.pt")
    with pytest.raises(Pose2RobotError, match="not a fine-tuning checkpoint"):
        export_skeleton(converted, tmp_path / "x.pt")
