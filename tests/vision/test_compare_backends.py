"""scripts/compare_backends.py without MediaPipe or real networks: fake estimators on the tiny LSPET-format
folder; the rotating interleaved order, the metrics wired to the labels, the ratio to MediaPipe, the skip
message when an estimator cannot be built, and the outputs."""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from pose2robot.errors import NoPersonDetected, Pose2RobotError
from pose2robot.twins.human.model import HumanTwin
from pose2robot.vision.image_io import read_image
from pose2robot.vision.result import PoseEstimate
from pose2robot.vision.skeleton3d import camera_to_body, normalise_root_relative
from pose2robot.vision.training.lspet import load_lspet

ROOT = Path(__file__).resolve().parents[2]


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("compare_backends", ROOT / "scripts" / "compare_backends.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class Fake:
    """Answers an image with ``labels[key] + offset_px``; ``needs_box``: finds nobody without a box. Appends
    its name to ``calls`` on every call."""

    def __init__(self, name: str, labels: dict[bytes, np.ndarray], calls: list[str], offset_px: float = 0.0,
                 needs_box: bool = False) -> None:  # fmt: skip
        self.name, self.labels, self.calls, self.offset_px, self.needs_box = name, labels, calls, offset_px, needs_box

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate:
        self.calls.append(self.name)
        if self.needs_box and box is None:
            raise NoPersonDetected("fake: nobody without a box")
        p = HumanTwin.default().rest_positions_m
        cam = normalise_root_relative(np.stack([p[:, 1], -p[:, 2], -p[:, 0]], axis=1))
        return PoseEstimate(camera_to_body(cam), self.labels[rgb.tobytes()] + self.offset_px, np.ones(15), 1.0, cam)

    def close(self) -> None:
        pass


def test_interleaved_rotates_the_order_and_runs_full_path_then_box() -> None:
    mod = _script()
    images = [np.full((8, 8, 3), k, np.uint8) for k in range(3)]
    labels = {im.tobytes(): np.zeros((15, 2)) for im in images}
    calls: list[str] = []
    ests = {n: Fake(n, labels, calls, needs_box=(n == "b")) for n in "abc"}
    full, boxed = mod.interleaved(ests, images, [(0.0, 0.0, 8.0, 8.0)] * 3)
    assert "".join(calls) == "abcabc" + "bcabca" + "cabcab"
    assert full["b"].found == [False] * 3 and boxed["b"].found == [True] * 3 and full["a"].found == [True] * 3
    assert np.isinf(full["b"].keypoints[0]).all() and len(full["a"].wall_s) == len(full["a"].cpu_s) == 3


def test_main_writes_the_tables_and_skips_what_cannot_be_built(tiny_lspet: Path, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    mod = _script()
    data = load_lspet(tiny_lspet)
    labels = {read_image(f).tobytes(): data.keypoints_px[i] for i, f in enumerate(data.files)}
    calls: list[str] = []

    def make(name: str, weights: Path, zero_shot: Path) -> Fake:
        if name == "zero_shot":
            raise Pose2RobotError("no import here")
        return Fake(name, labels, calls, offset_px=500.0 if name == "mediapipe" else 0.0)

    monkeypatch.setattr(mod, "make", make)
    out = tmp_path / "cmp"
    assert mod.main(["--lspet", str(tiny_lspet), "--out", str(out)]) == 0
    res = json.loads((out / "compare.json").read_text())
    assert res["images"] == 1 and res["skipped"] == {"zero_shot": "no import here"}
    ours, mp = res["estimators"]["finetuned"], res["estimators"]["mediapipe"]
    assert ours["pck02"] == pytest.approx(1.0) and ours["pck02_labelled_box"] == pytest.approx(1.0)
    assert mp["pck02"] == pytest.approx(0.0) and mp["detected"] == pytest.approx(1.0)
    assert ours["pck02_per_joint"]["left_knee"] == pytest.approx(1.0)
    ratio = ours["ratio_to_mediapipe"]
    assert ratio["of_medians"] == pytest.approx(ours["latency_ms_median"] / mp["latency_ms_median"])
    assert "ratio_to_mediapipe" not in mp
    table = (out / "compare.md").read_text()
    assert "Skipped zero_shot: no import here" in table and "MediaPipe 0.10.14 full" in table
    assert (out / "pck_per_joint.png").stat().st_size > 0


def test_main_refuses_a_folder_without_annotations(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _script().main(["--lspet", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "annotations.json" in capsys.readouterr().err
