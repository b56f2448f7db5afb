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


class _KeypointsOf:
    """Estimator stand-in: answers each render with fixed keypoints (NoPersonDetected for a black one)."""

    def __init__(self, keypoints_px: np.ndarray) -> None:
        self.keypoints_px = keypoints_px

    def estimate(self, rgb: np.ndarray):  # noqa: ANN201
        from types import SimpleNamespace

        from pose2robot.errors import NoPersonDetected

        if not rgb.any():
            raise NoPersonDetected("fake: nobody")
        moved = self.keypoints_px.copy()
        moved[J.LEFT_WRIST] += [3.0 * rgb[0, 0, 0], 0.0]  # a different 2D pose for every render
        return SimpleNamespace(keypoints_2d_px=moved)


def _detections_shard(folder: Path, n: int = 12) -> Path:
    rng = np.random.default_rng(3)
    images = np.full((n, 16, 16, 3), 1 + np.arange(n)[:, None, None, None], np.uint8)
    images[0] = 0  # nobody found there: skipped
    kp3d = rng.normal(0, 0.3, (n, 15, 3)).astype(np.float32)
    folder.mkdir(exist_ok=True)
    np.savez(folder / "synth_train_000.npz", images=images, kp3d_cam=kp3d, kp2d=np.zeros((n, 15, 2)),
             vis=np.ones((n, 15)))  # fmt: skip
    return folder / "synth_train_000.npz"


def test_detection_pairs_are_the_estimators_normalised_2d_with_the_3d_labels(tmp_path: Path) -> None:
    from pose2robot.vision.lifter import detection_pairs
    from pose2robot.vision.skeleton3d import normalise_root_relative

    shard = _detections_shard(tmp_path / "synth")
    kp = np.random.default_rng(4).uniform(0, 100, (15, 2))
    pairs = detection_pairs(_KeypointsOf(kp), [shard])
    assert pairs["kp2d_normalised"].shape == (11, 15, 2) and pairs["kp3d"].shape == (11, 15, 3)
    with np.load(shard) as z:
        for k in (0, 3, 10):  # pair k is render k + 1 (render 0 found nobody): its 2D and its 3D
            moved = kp.copy()
            moved[J.LEFT_WRIST] += [3.0 * (k + 2), 0.0]
            np.testing.assert_allclose(pairs["kp2d_normalised"][k], normalise_2d(moved), atol=1e-6)
            np.testing.assert_allclose(pairs["kp3d"][k], normalise_root_relative(z["kp3d_cam"][k + 1].astype(float)),
                                       atol=1e-6)  # fmt: skip
    assert len(detection_pairs(_KeypointsOf(kp), [shard], limit=5)["kp3d"]) == 4


def test_train_lifter_on_detections_from_an_init(tiny_mocap: Path, tmp_path: Path) -> None:
    from pose2robot.cli.main import main
    from pose2robot.resources import asset_path
    from pose2robot.vision.lifter import detection_pairs

    pairs = detection_pairs(_KeypointsOf(np.random.default_rng(5).uniform(0, 100, (15, 2))),
                            [_detections_shard(tmp_path / "synth")])  # fmt: skip
    np.savez(tmp_path / "det.npz", **pairs)
    shipped = asset_path("weights", "posenet.pt")
    out = tmp_path / "lift"
    assert main(["train-lifter", "--mocap", str(tiny_mocap), "--out", str(out), "--pairs", "200", "--steps", "20",
                 "--batch-size", "32", "--init", str(shipped), "--detections", str(tmp_path / "det.npz"),
                 "--lr", "1e-4"]) == 0  # fmt: skip
    saved = torch.load(out / "lifter.pt", weights_only=False)
    assert np.isfinite(saved["val_mpjpe_mm_detected"]) and saved["train_config"]["init"] == str(shipped)
    from pose2robot.vision.runtime import read_weights

    assert saved["model_config"] == read_weights(shipped)["lifter"]["model_config"]  # the init's width
    assert (out / "metrics.csv").read_text().splitlines()[0].endswith("val_mpjpe_mm_detected")


@pytest.mark.parametrize("bad", ["missing", "not-npz", "fraction"])
def test_train_lifter_bad_detections_exit_2(tiny_mocap: Path, tmp_path: Path, bad: str,
                                            capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    from pose2robot.cli.main import main

    det = tmp_path / "det.npz"
    if bad == "not-npz":
        det.write_text("hello")
    args = ["train-lifter", "--mocap", str(tiny_mocap), "--out", str(tmp_path / "lift"), "--pairs", "200",
            "--steps", "5", "--batch-size", "32", "--detections", str(det)]  # fmt: skip
    if bad == "fraction":
        np.savez(det, kp2d_normalised=np.zeros((20, 15, 2)), kp3d=np.zeros((20, 15, 3)))
        args += ["--detected-fraction", "1.5"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert ("detected_fraction" in err) if bad == "fraction" else ("not a detections file" in err)
