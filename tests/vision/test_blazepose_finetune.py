"""The fine-tuning loop on a tiny stick-figure LSPET folder: checkpoints, metrics, resume (slow: it trains
a few steps of the 3.1 M network on the CPU), and its crops' labels."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.blazepose.finetune import FinetuneConfig, finetune
from pose2robot.vision.blazepose.finetune_data import CropAugment, make_crop
from pose2robot.vision.blazepose.network import BlazePoseGhum
from pose2robot.vision.blazepose.weights import read_state


def test_crop_labels_follow_the_crop() -> None:
    rgb = np.zeros((200, 200, 3), np.uint8)
    kp = np.tile([100.0, 100.0], (15, 1))
    kp[J.LEFT_HIP], kp[J.RIGHT_HIP], kp[J.NECK] = [110.0, 120.0], [90.0, 120.0], [100.0, 60.0]
    kp[J.LEFT_WRIST] = [150.0, 80.0]
    rgb[79:82, 149:152] = 255  # a dot on the left wrist
    vis = np.ones(15, bool)
    for seed in range(6):
        for p_flip, label in ((0.0, J.LEFT_WRIST), (1.0, J.RIGHT_WRIST)):  # mirrored: the left wrist looks right
            aug = CropAugment(p_flip=p_flip, colour=0.0)
            crop, coords, visible = make_crop(rgb, kp, vis, 128, np.random.default_rng(seed), aug)
            y, x = np.unravel_index(np.argmax(crop.sum(-1)), crop.shape[:2])
            assert visible[label]
            np.testing.assert_allclose(coords[label] * 128 - 0.5, [x, y], atol=1.5)


@pytest.mark.slow
def test_finetune_checkpoints_and_resumes(tiny_lspet: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    init = tmp_path / "converted.pt"
    torch.save({"model": BlazePoseGhum().state_dict(), "model_config": {"heatmaps": False}}, init)
    cfg = FinetuneConfig(lspet_dir=tiny_lspet, out_dir=tmp_path / "run", init=init, epochs=1, batch_size=4,
                         train_images=8, val_images=1, warmup_steps=1)  # fmt: skip
    best = finetune(cfg)
    assert best.is_file() and (tmp_path / "run" / "last.pt").is_file()
    assert read_state(tmp_path / "run" / "last.pt")["epoch"] == 1
    finetune(dataclasses.replace(cfg, epochs=2, resume=True))
    last = read_state(tmp_path / "run" / "last.pt")
    assert last["epoch"] == 2 and last["step"] == 4
    rows = list(csv.DictReader((tmp_path / "run" / "metrics.csv").open()))
    assert [r["epoch"] for r in rows] == ["0", "1", "2"]
    assert "resumed" in (tmp_path / "run" / "train.log").read_text()


def test_swap_tolerant_2d_loss() -> None:
    from pose2robot.vision.augment import SWAP
    from pose2robot.vision.blazepose.finetune import losses
    from pose2robot.vision.blazepose.heads import skeleton_from_import

    torch.manual_seed(0)
    model = skeleton_from_import(BlazePoseGhum()).eval()
    x = torch.rand(2, 3, 160, 160)
    with torch.no_grad():
        pred = model(x).coords
    labels = pred[:, torch.from_numpy(SWAP.copy())]  # the prediction is the mirrored label on both photos
    vis = torch.ones(2, 15, dtype=torch.bool)
    with torch.no_grad():
        plain = losses(model, model, x, labels, vis, swap_tolerant=False)["2d"]
        tolerant = losses(model, model, x, labels, vis, swap_tolerant=True)["2d"]
        exact = losses(model, model, x, pred, vis, swap_tolerant=True)["2d"]
    assert float(plain) > 1e-3 and float(tolerant) < 1e-6 and float(exact) < 1e-6


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--arch", "blazepose", "--trainable", "stage8,bogus"], "unknown trunk part(s) bogus; valid: stem"),
        (["--arch", "posenet", "--trainable", "stage8"], "--trainable applies to --arch blazepose"),
    ],
)
def test_train_trainable_parts_are_checked_before_training(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pose2robot.cli.main import main

    init = tmp_path / "init.pt"
    code = main(["train", "--lspet", str(tmp_path), "--out", str(tmp_path / "run"), "--init", str(init), *argv])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
