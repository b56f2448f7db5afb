"""The vision scripts of the model card run end to end on tiny inputs: detect_renders.py (the lifter's detection
pairs). compare_weights.py and bench_vision.py are thin loops over ``vision.training.evaluate.estimate_keypoints``,
which tests/vision/test_evaluate.py tests."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _script(name: str):  # noqa: ANN202
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
