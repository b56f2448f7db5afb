"""The 2D -> 3D lifter: input normalisation, exact training pairs, training plumbing, use in the estimator."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from pose2robot.cli import vision_cmds
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.lifter import Lifter, NoiseConfig, corrupt, make_pairs, normalise_2d
from pose2robot.vision.skeleton3d import NOMINAL_STATURE_CHAIN_M, stature_chain
from pose2robot.vision.synth.poses import sample_rom_pose

DATA = Path(__file__).resolve().parents[1] / "data"


def test_normalisation_drops_translation_and_scale() -> None:
    kp = np.random.default_rng(0).uniform(0, 300, (15, 2))
    n = normalise_2d(kp)
    np.testing.assert_allclose(n[J.PELVIS], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sqrt(np.mean(np.sum(n**2, axis=1))), 1.0)
    np.testing.assert_allclose(normalise_2d(3.7 * kp + [40.0, -12.0]), n, atol=1e-12)


def test_training_pairs_are_one_pose_seen_by_one_camera() -> None:
    """2D and 3D of a pair agree: the 2D is (nearly, up to perspective) a scaled copy of the 3D's x, y."""
    rng = np.random.default_rng(1)
    poses = np.stack([sample_rom_pose(rng) for _ in range(4)])
    kp2, kp3 = make_pairs(rng, poses, 40, p_rom=0.3)
    assert kp2.shape == (40, 15, 2) and kp3.shape == (40, 15, 3)
    np.testing.assert_allclose(kp3[:, J.PELVIS], 0.0, atol=1e-6)
    np.testing.assert_allclose(stature_chain(kp3), NOMINAL_STATURE_CHAIN_M, rtol=1e-5)

    def rms(a: np.ndarray, b: np.ndarray) -> float:  # 2D input vs the orthographic view of a 3D label
        return float(np.sqrt(np.mean(np.sum((a - normalise_2d(b[:, :2])) ** 2, axis=1))))

    matched = np.array([rms(a, b) for a, b in zip(kp2, kp3, strict=True)])
    shuffled = np.array([rms(a, b) for a, b in zip(kp2, np.roll(kp3, 1, axis=0), strict=True)])
    swapped = np.array([rms(a, b[:, [1, 0, 2]]) for a, b in zip(kp2, kp3, strict=True)])
    # perspective (cameras 2-6 m away) leaves a residual of ~0.06 of the body radius, never 0.3
    assert np.median(matched) < 0.1 and matched.max() < 0.3
    assert np.median(shuffled) > 2 * np.median(matched) and np.median(swapped) > 3 * np.median(matched)


def test_corruption_keeps_normalisation_and_changes_points() -> None:
    rng = np.random.default_rng(2)
    kp2, _ = make_pairs(rng, np.stack([sample_rom_pose(rng)]), 8, p_rom=0.0)
    noisy = corrupt(rng, kp2, NoiseConfig(sigma_max=0.05))
    np.testing.assert_allclose(noisy[:, J.PELVIS], 0.0, atol=1e-6)
    assert np.abs(noisy - kp2).max() > 1e-3
    swapped = corrupt(rng, kp2, NoiseConfig(sigma_max=0.0, p_outlier=0.0, p_limb_swap=1.0))
    np.testing.assert_allclose(swapped[:, J.LEFT_WRIST], kp2[:, J.RIGHT_WRIST], atol=1e-6)
    np.testing.assert_allclose(swapped[:, J.RIGHT_KNEE], kp2[:, J.LEFT_KNEE], atol=1e-6)
    np.testing.assert_allclose(swapped[:, J.HEAD], kp2[:, J.HEAD], atol=1e-6)
    assert Lifter()(torch.from_numpy(noisy)).shape == (8, 15, 3)


@pytest.fixture(scope="module")
def tiny_mocap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The test walk twice: one take name of the training split, one of the held-out split (walk_01)."""
    root = tmp_path_factory.mktemp("mocap")
    shutil.copy(DATA / "bandai_style_walk.bvh", root / "walk_00.bvh")
    shutil.copy(DATA / "bandai_style_walk.bvh", root / "walk_01.bvh")
    return root


def test_train_lifter_cli_and_estimator_use(tiny_mocap: Path, tmp_path: Path) -> None:
    parser = __import__("argparse").ArgumentParser()
    vision_cmds.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["train-lifter", "--mocap", str(tiny_mocap), "--out", str(tmp_path / "lift"),
                              "--pairs", "200", "--steps", "30", "--batch-size", "32"])  # fmt: skip
    assert args.func(args) == 0
    saved = torch.load(tmp_path / "lift" / "lifter.pt", weights_only=False)
    assert saved["step"] == 30 and np.isfinite(saved["val_mpjpe_mm_noisy"])

    from pose2robot.resources import asset_path
    from pose2robot.vision.estimator import PoseEstimator
    from pose2robot.vision.runtime import LifterRunner, export_weights, read_weights, weights_parts

    export_weights(asset_path("weights", "posenet.pt"), tmp_path / "w.pt", lifter=tmp_path / "lift" / "lifter.pt")
    assert weights_parts(tmp_path / "w.pt") == {"lifter"}
    import cv2

    rgb = cv2.cvtColor(cv2.imread(str(DATA / "vision" / "person_a.png")), cv2.COLOR_BGR2RGB)
    with PoseEstimator(tmp_path / "w.pt", threads=1) as est:
        res = est.estimate(rgb)
    lifter = LifterRunner(read_weights(tmp_path / "w.pt")["lifter"])
    np.testing.assert_allclose(res.joints_camera_m, lifter.run(res.keypoints_2d_px), atol=1e-6)
    with PoseEstimator(threads=1) as plain:
        assert np.abs(plain.estimate(rgb).joints_camera_m - res.joints_camera_m).max() > 1e-3


def test_lift_without_a_shipped_lifter_is_refused(tmp_path: Path) -> None:
    from pose2robot.errors import Pose2RobotError
    from pose2robot.resources import asset_path
    from pose2robot.vision.estimator import PoseEstimator
    from pose2robot.vision.runtime import export_weights

    export_weights(asset_path("weights", "posenet.pt"), tmp_path / "plain.pt")  # model only
    with PoseEstimator(tmp_path / "plain.pt", threads=1) as est:
        assert not est.has_lifter
        with pytest.raises(Pose2RobotError, match="ships no lifter"):
            est.lift(np.zeros((15, 2)))
