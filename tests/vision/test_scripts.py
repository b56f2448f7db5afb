"""The vision scripts of the model card run end to end on tiny inputs: compare_weights.py (PCK of weights x
crop scales, interleaved latency) and detect_renders.py (the lifter's detection pairs)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from pose2robot.resources import asset_path
from pose2robot.vision import evaluate
from pose2robot.vision.estimator import PoseEstimator

ROOT = Path(__file__).resolve().parents[2]


def _script(name: str):  # noqa: ANN202
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_compare_weights_agrees_with_evaluate(tiny_lspet: Path, capsys: pytest.CaptureFixture[str]) -> None:
    shipped = asset_path("weights", "posenet.pt")
    assert _script("compare_weights").main(["--lspet", str(tiny_lspet), "--weights", str(shipped), "--crop-scale",
                                            "1.5", "1.7", "--train-every", "3", "--repeat", "1"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert list(out) == [f"{shipped}@1.5", f"{shipped}@1.7"]
    with PoseEstimator(shipped, threads=1, crop_scale=1.7) as est:
        expected = evaluate._lspet_eval(est, tiny_lspet, None)["pck02"]
    assert out[f"{shipped}@1.7"]["pck02_val"] == pytest.approx(expected)  # same photos, same PCK as evaluate
    for row in out.values():
        assert 0.0 <= row["pck02_train"] <= 1.0 and row["latency_ms_median"] > 0
    assert out[f"{shipped}@1.5"]["latency_ratio_to_first"] == 1.0


def test_detect_renders_writes_pairs_of_the_shipped_estimator(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    import cv2

    person = cv2.cvtColor(cv2.imread(str(ROOT / "tests" / "data" / "vision" / "person_a.png")), cv2.COLOR_BGR2RGB)
    images = np.stack([cv2.resize(person, (128, 128)), np.zeros((128, 128, 3), np.uint8)])
    kp3d = np.random.default_rng(0).normal(0, 0.3, (2, 15, 3)).astype(np.float32)
    (tmp_path / "synth").mkdir()
    np.savez(tmp_path / "synth" / "synth_train_000.npz", images=images, kp3d_cam=kp3d, kp2d=np.zeros((2, 15, 2)),
             vis=np.ones((2, 15)))  # fmt: skip
    out = tmp_path / "det.npz"
    assert _script("detect_renders").main(["--synth", str(tmp_path / "synth"), "--out", str(out)]) == 0
    assert "1 detections" in capsys.readouterr().out  # the black render has nobody
    with np.load(out) as z:
        assert z["kp2d_normalised"].shape == (1, 15, 2) and z["kp3d"].shape == (1, 15, 3)
        assert str(z["split"]) == "train"
    with pytest.raises(SystemExit):
        _script("detect_renders").main(["--synth", str(tmp_path / "synth"), "--out", str(out), "--split", "val"])
