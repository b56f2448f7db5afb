"""Training plumbing on a tiny LSPET-format folder: steps run, checkpoints resume, metrics are logged."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import torch

from pose2robot.cli import vision_cmds
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.cache import load_lspet_cache
from pose2robot.vision.losses import LossWeights, gaussian_targets, pose_losses
from pose2robot.vision.model import PoseNet
from pose2robot.vision.runtime import load_posenet
from pose2robot.vision.train import TrainConfig, train
from pose2robot.vision.training.lspet import load_lspet, split_indices, to_ours


def test_lspet_mapping_adds_pelvis_between_hips(tiny_lspet: Path) -> None:
    kp14 = np.arange(28, dtype=float).reshape(14, 2)
    vis14 = np.ones(14)
    vis14[3] = 0  # left hip hidden -> pelvis hidden
    kp, vis = to_ours(kp14, vis14)
    np.testing.assert_allclose(kp[J.RIGHT_ANKLE], kp14[0])
    np.testing.assert_allclose(kp[J.HEAD], kp14[13])
    np.testing.assert_allclose(kp[J.PELVIS], 0.5 * (kp14[2] + kp14[3]))
    assert not vis[J.PELVIS] and not vis[J.LEFT_HIP] and vis[J.RIGHT_HIP]
    data = load_lspet(tiny_lspet)
    assert len(data) == 10 and data.keypoints_px.shape == (10, 15, 2)


def test_validation_split_is_the_last_tenth() -> None:
    train_idx, val_idx = split_indices(7000)
    assert val_idx[0] == 6300 and val_idx[-1] == 6999 and len(train_idx) == 6300


def test_losses_are_small_at_the_label() -> None:
    coords = torch.rand(2, 15, 2) * 0.8 + 0.1
    logits = torch.log(gaussian_targets(coords, 32, 1.0) + 1e-9)
    model_like = type("O", (), {})()
    model_like.heatmap_logits, model_like.coords_2d = logits, coords
    model_like.joints_3d, model_like.confidence_logits = torch.zeros(2, 15, 3), torch.zeros(2, 15)
    model_like.person_logit = torch.zeros(2)
    terms = pose_losses(
        model_like,
        coords,
        torch.ones(2, 15, dtype=torch.bool),
        torch.zeros(2, 15, 3),
        torch.tensor([True, False]),
        torch.tensor([True, True]),
        LossWeights(),
    )
    assert terms["coords"] < 1e-6 and terms["joints_3d"] < 1e-6
    worse = pose_losses(
        model_like,
        coords.flip(1),
        torch.ones(2, 15, dtype=torch.bool),
        torch.zeros(2, 15, 3),
        torch.tensor([True, False]),
        torch.tensor([True, True]),
        LossWeights(),
    )
    assert worse["heatmap"] > terms["heatmap"] + 1.0


def test_train_resume_and_cli(tiny_lspet: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    cfg = TrainConfig(
        lspet_dir=tiny_lspet,
        out_dir=out,
        cache_dir=tmp_path / "cache",
        epochs=1,
        batch_size=3,
        warmup_steps=1,
    )
    last = train(cfg)
    state = torch.load(last, weights_only=False)
    assert state["step"] == 3  # 9 training images / batch 3
    assert (out / "best.pt").is_file()
    assert isinstance(load_posenet(last), PoseNet)
    bank = load_lspet_cache(tiny_lspet, tmp_path / "cache")
    assert bank.images.shape == (10, 256, 256, 3)
    # resume through the CLI for one more epoch
    parser = __import__("argparse").ArgumentParser()
    vision_cmds.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        [
            "train",
            "--lspet",
            str(tiny_lspet),
            "--out",
            str(out),
            "--cache",
            str(tmp_path / "cache"),
            "--epochs",
            "2",
            "--batch-size",
            "3",
            "--resume",
        ]
    )
    assert args.func(args) == 0
    assert torch.load(last, weights_only=False)["step"] == 6
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    assert all(np.isfinite(float(r["loss"])) and 0 <= float(r["val_pck02"]) <= 1 for r in rows)
    assert all(0 <= float(r["val_pck02_whole"]) <= 1 for r in rows)


def test_warm_start_and_roles(tiny_lspet: Path, tmp_path: Path) -> None:
    """--init copies the weights (then trains on a fresh schedule); --role find selects best.pt on whole images."""
    base = TrainConfig(lspet_dir=tiny_lspet, out_dir=tmp_path / "a", cache_dir=tmp_path / "cache", epochs=1,
                       batch_size=3, warmup_steps=1, lr=1e-9)  # fmt: skip
    first = torch.load(train(base), weights_only=False)
    parser = __import__("argparse").ArgumentParser()
    vision_cmds.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["train", "--lspet", str(tiny_lspet), "--out", str(tmp_path / "b"), "--cache",
                              str(tmp_path / "cache"), "--epochs", "1", "--batch-size", "3", "--lr", "1e-9",
                              "--seed", "1", "--init", str(tmp_path / "a" / "last.pt"), "--role", "find"])  # fmt: skip
    assert args.func(args) == 0
    second = torch.load(tmp_path / "b" / "last.pt", weights_only=False)
    assert second["step"] == 3 and second["train_config"]["select_metric"] == "pck02_whole"
    assert second["train_config"]["augment"]["p_whole"] > 0
    w1, w2 = first["model"]["heatmap_head.weight"], second["model"]["heatmap_head.weight"]
    assert torch.allclose(w1, w2, atol=1e-5)  # lr 1e-9: still the copied weights
    torch.manual_seed(1)
    own_init = PoseNet().state_dict()["heatmap_head.weight"]  # what seed 1 would start from without --init
    assert not torch.allclose(w2, own_init, atol=1e-3)
