"""Synthetic samples: labels agree with the camera, visibility flags, reproducibility, pools and shards."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.synth.appearance import BackgroundBank, person_free_patches
from pose2robot.vision.synth.body import PART_NAMES
from pose2robot.vision.synth.generate import SynthConfig, SynthGenerator, joint_visibility
from pose2robot.vision.synth.poses import MocapPool, take_is_validation

DATA = Path(__file__).parents[1] / "data"
ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def batch():
    return SynthGenerator(SynthConfig(size=96), seed=7).batch(12)


def test_kp2d_is_the_projection_of_kp3d_cam(batch):
    p = batch["kp3d_cam"].astype(float)
    uv = p[..., :2] / p[..., 2:] * batch["K"][:, None, [0, 1], [0, 1]] + batch["K"][:, None, :2, 2]
    np.testing.assert_allclose(uv, batch["kp2d"], atol=1e-3)


def test_body_frame_labels_are_a_rigid_copy_of_camera_labels(batch):
    cam, body = batch["kp3d_cam"].astype(float), batch["kp3d_body"].astype(float)
    np.testing.assert_allclose(body[:, J.PELVIS], 0.0, atol=1e-6)
    d_cam = np.linalg.norm(cam[:, :, None] - cam[:, None], axis=-1)
    d_body = np.linalg.norm(body[:, :, None] - body[:, None], axis=-1)
    np.testing.assert_allclose(d_cam, d_body, atol=1e-5)
    left = body[:, J.LEFT_HIP] - body[:, J.RIGHT_HIP]
    assert np.all(left[:, 1] > 0)  # body frame y points to the person's left


def test_visible_joints_lie_in_the_silhouette_box(batch):
    for kp, vis, box in zip(batch["kp2d"], batch["vis"], batch["bbox"], strict=True):
        shown = kp[vis == 2]
        assert len(shown) >= 3
        assert np.all((shown >= box[:2] - 1.5) & (shown <= box[2:] + 1.5))
        inside = (kp[:, 0] >= -0.5) & (kp[:, 0] < 95.5) & (kp[:, 1] >= -0.5) & (kp[:, 1] < 95.5)
        assert np.array_equal(vis > 0, inside & (vis > 0)) and np.all(vis[~inside] == 0)


def test_shapes_and_types(batch):
    assert batch["images"].shape == (12, 96, 96, 3) and batch["images"].dtype == np.uint8
    assert batch["vis"].dtype == np.uint8 and set(np.unique(batch["vis"])) <= {0, 1, 2}
    meta = json.loads(batch["meta"][0])
    assert meta["pose"] == "range_of_motion" and meta["index"] == 0 and 1.5 <= meta["stature_m"] <= 1.95


def test_samples_are_reproducible_by_index():
    gen = SynthGenerator(SynthConfig(size=64), seed=3)
    a, b = gen.sample_at(5), SynthGenerator(SynthConfig(size=64), seed=3).sample_at(5)
    np.testing.assert_array_equal(a.image, b.image)
    np.testing.assert_array_equal(a.kp2d, b.kp2d)
    assert not np.array_equal(gen.sample_at(6).kp2d, a.kp2d)


def test_visibility_flags():
    part = np.full((20, 20), -1, dtype=np.int16)
    part[:, :10] = PART_NAMES.index("left_thigh")
    part[:, 10:] = PART_NAMES.index("right_forearm")
    uv = np.full((15, 2), 5.0)
    uv[J.RIGHT_WRIST] = (15, 5)
    uv[J.LEFT_ANKLE] = (25, 5)  # outside the image
    uv[J.LEFT_HIP] = (5, 15)
    z = np.ones(15)
    z[J.HEAD] = -1.0  # behind the camera
    occ = np.zeros((20, 20), dtype=bool)
    occ[15, 5] = True
    vis = joint_visibility(uv, z, part, list(PART_NAMES), occ)
    assert vis[J.LEFT_KNEE] == 2  # on its own thigh
    assert vis[J.RIGHT_WRIST] == 2  # on its forearm
    assert vis[J.NECK] == 1  # covered by the left thigh: hidden
    assert vis[J.LEFT_HIP] == 1  # own part, but under an occluder
    assert vis[J.LEFT_ANKLE] == 0 and vis[J.HEAD] == 0


def test_config_is_validated():
    with pytest.raises(InvalidInput, match="p_occluder"):
        SynthConfig(p_occluder=1.5)
    with pytest.raises(InvalidInput, match="distance_m"):
        SynthConfig(distance_m=(5.0, 2.0))


def test_person_free_patches_avoid_the_person():
    image = np.zeros((200, 300, 3), np.uint8)
    kp = np.array([[140.0, 60.0], [160.0, 140.0]])
    patches = person_free_patches(image, kp)
    assert patches
    for x0, y0, side in patches:
        assert side >= 32 and x0 >= 0 and y0 >= 0 and x0 + side <= 300 and y0 + side <= 200
        grown_x, grown_y = (135 - 4, 165 + 4), (40 - 4, 160 + 4)
        overlap_x = x0 < grown_x[1] and x0 + side > grown_x[0]
        overlap_y = y0 < grown_y[1] and y0 + side > grown_y[0]
        assert not (overlap_x and overlap_y)


def _mocap_dir(tmp_path: Path) -> Path:
    names = [f"walk_{i:02d}" for i in range(30)]
    src = (DATA / "bandai_style_walk.bvh").read_text()
    for name in names:
        (tmp_path / "src").mkdir(parents=True, exist_ok=True)
        (tmp_path / "src" / f"{name}.bvh").write_text(src)
    return tmp_path


def test_mocap_pool_split_by_take_and_generation(tmp_path):
    root = _mocap_dir(tmp_path)
    train, val = MocapPool.load(root, "train", target_fps=15), MocapPool.load(root, "val", target_fps=15)
    assert not set(train.takes) & set(val.takes) and len(train.takes) + len(val.takes) == 30
    assert all(take_is_validation(t.split("/")[-1]) for t in val.takes)
    assert len(train) == 6 * len(train.takes)  # 12 frames at 30 fps -> every 2nd
    gen = SynthGenerator(SynthConfig(size=64, p_sampled_pose=0.0), train, seed=0)
    meta = json.loads(gen.batch(3)["meta"][1])
    assert meta["pose"] == "mocap" and meta["take"] in train.takes
    with pytest.raises(InvalidInput, match="no loadable"):
        MocapPool.load(tmp_path / "nothing_here", "train")


def _fake_lspet(root: Path) -> Path:
    rng = np.random.default_rng(0)
    records = []
    (root / "images").mkdir(parents=True)
    for i in range(10):
        img = rng.integers(0, 255, (120, 200, 3), dtype=np.uint8)
        cv2.imwrite(str(root / "images" / f"im{i:05d}.jpg"), img)
        kp = np.column_stack([rng.uniform(90, 110, 14), rng.uniform(20, 100, 14)])
        records.append(
            {
                "file": f"images/im{i:05d}.jpg",
                "lspet_index_1based": i + 1,
                "keypoints_xy": kp.tolist(),
                "visible": [1] * 14,
            }
        )
    (root / "annotations.json").write_text(json.dumps({"joint_names": [], "images": records}))
    return root


def test_background_bank_and_make_synth_script(tmp_path):
    lspet = _fake_lspet(tmp_path / "lspet")
    bank = BackgroundBank.from_lspet(lspet, "train", 48)
    assert bank.patches.shape[1:] == (48, 48, 3) and len(bank) >= 9
    spec = importlib.util.spec_from_file_location("make_synth", ROOT / "scripts" / "make_synth.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    mocap = _mocap_dir(tmp_path / "mocap")
    out = tmp_path / "out"
    assert (
        script.main(
            [
                "--mocap",
                str(mocap),
                "--lspet",
                str(lspet),
                "--out",
                str(out),
                "--n",
                "5",
                "--size",
                "48",
                "--seed",
                "2",
                "--shard-size",
                "3",
            ]
        )
        == 0
    )
    shards = sorted(out.glob("*.npz"))
    assert [p.name for p in shards] == ["synth_train_2_0000.npz", "synth_train_2_0001.npz"]
    with np.load(shards[1]) as z:
        assert z["images"].shape == (2, 48, 48, 3) and z["kp3d_body"].shape == (2, 15, 3)
        assert json.loads(str(z["config"]))["size"] == 48
    shutil.rmtree(out)
