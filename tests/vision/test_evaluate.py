"""``pose2robot evaluate``: the shared estimate loop, the metrics wired to the right labels (oracle and wrong
fake backends on a tiny LSPET-format folder and a tiny held-out render shard), and the real command writes
its outputs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pose2robot.cli.main import main
from pose2robot.errors import NoPersonDetected
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.model import HumanTwin
from pose2robot.vision.image_io import read_image
from pose2robot.vision.result import PoseEstimate
from pose2robot.vision.skeleton3d import camera_to_body, normalise_root_relative
from pose2robot.vision.training import evaluate
from pose2robot.vision.training.lspet import load_lspet


class LabelBackend:
    """Answers every image with its own labels (``offset_px`` added; ``needs_box``: finds nobody alone)."""

    name = "fake"

    def __init__(self, labels_2d: dict[bytes, np.ndarray], labels_3d: dict[bytes, np.ndarray] | None = None,
                 offset_px: float = 0.0, needs_box: bool = False) -> None:  # fmt: skip
        self.labels_2d, self.labels_3d = labels_2d, labels_3d or {}
        self.offset_px, self.needs_box = offset_px, needs_box

    def estimate(self, rgb: np.ndarray, box: object = None) -> PoseEstimate:
        key = rgb.tobytes()
        if self.needs_box and box is None:
            raise NoPersonDetected("fake: no person without a box")
        cam = self.labels_3d.get(key, normalise_root_relative(_camera_rest()))
        return PoseEstimate(camera_to_body(cam), self.labels_2d[key] + self.offset_px, np.ones(15), 1.0, cam)


def _camera_rest() -> np.ndarray:
    """The twin's rest pose in camera axes of a camera it faces (x right = body y, y down = -z, z = -x)."""
    p = HumanTwin.default().rest_positions_m
    return np.stack([p[:, 1], -p[:, 2], -p[:, 0]], axis=1)


def _lspet_labels(root: Path) -> dict[bytes, np.ndarray]:
    data = load_lspet(root)
    return {read_image(f).tobytes(): data.keypoints_px[i] for i, f in enumerate(data.files)}


@pytest.mark.parametrize(
    "offset, needs_box, pck, boxed, detected",
    [(0.0, False, 1.0, 1.0, 1.0), (500.0, False, 0.0, 0.0, 1.0), (0.0, True, 0.0, 1.0, 0.0)],
    ids=["exact", "far-off", "finds-nobody-alone"],
)
def test_lspet_pck_uses_the_labels(tiny_lspet: Path, offset: float, needs_box: bool, pck: float, boxed: float,
                                   detected: float) -> None:  # fmt: skip
    res = evaluate._lspet_eval(LabelBackend(_lspet_labels(tiny_lspet), offset_px=offset, needs_box=needs_box),
                               tiny_lspet, None)  # fmt: skip
    assert res["images"] == 1  # the last 10 % of 10
    assert res["pck02"] == pytest.approx(pck) and res["pck02_labelled_box"] == pytest.approx(boxed)
    assert res["detected"] == pytest.approx(detected)


def _render_shard(folder: Path, n: int = 3) -> tuple[dict[bytes, np.ndarray], dict[bytes, np.ndarray]]:
    rng = np.random.default_rng(0)
    images = rng.integers(0, 255, (n, 64, 64, 3), dtype=np.uint8)
    kp3d = np.stack([_camera_rest() + rng.normal(0, 0.02, (15, 3)) for _ in range(n)])
    kp2d = rng.uniform(10, 50, (n, 15, 2))
    folder.mkdir(exist_ok=True)
    vis = np.ones((n, 15), bool)
    vis[:, 3] = False  # a joint the renderer marks hidden is not counted
    np.savez(folder / "synth_val_000.npz", images=images, kp3d_cam=kp3d.astype(np.float32),
             kp2d=kp2d.astype(np.float32), vis=vis)  # fmt: skip
    keys = [im.tobytes() for im in images]
    labels_3d = {k: normalise_root_relative(kp3d[i].astype(np.float32).astype(float)) for i, k in enumerate(keys)}
    return dict(zip(keys, kp2d, strict=True)), labels_3d


def test_render_mpjpe_uses_the_labels(tmp_path: Path) -> None:
    labels_2d, labels_3d = _render_shard(tmp_path / "synth")
    exact = evaluate._synth_eval(LabelBackend(labels_2d, labels_3d), tmp_path / "synth", None)
    assert exact["renders"] == 3 and exact["detected"] == 1.0
    assert exact["mpjpe_root_mm"] < 1e-3 and exact["pa_mpjpe_mm"] < 1e-3 and exact["mpjpe_body_frame_mm"] < 1e-3
    assert exact["accuracy_type_i_pct_mean"] == pytest.approx(100.0, abs=1e-6)
    assert exact["pck02_2d"] == pytest.approx(1.0)
    rest = evaluate._synth_eval(LabelBackend(labels_2d), tmp_path / "synth", None)  # always the rest pose
    assert rest["mpjpe_root_mm"] > 5.0  # the labels are the rest pose plus 2 cm noise
    far = evaluate._synth_eval(LabelBackend(labels_2d, labels_3d, offset_px=500.0), tmp_path / "synth", None)
    assert far["pck02_2d"] == pytest.approx(0.0) and far["mpjpe_root_mm"] < 1e-3  # 2D alone is judged


def test_evaluate_command_writes_its_outputs(tiny_lspet: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """The real command on the shipped PoseNet weights: summary, per-joint table and plot (values not judged);
    ``ours``, PoseNet's deprecated name, still selects it (reported under its name, posenet)."""
    _render_shard(tmp_path / "synth", n=2)
    out = tmp_path / "eval"
    assert main(["evaluate", "--lspet", str(tiny_lspet), "--synth", str(tmp_path / "synth"), "--out", str(out),
                 "--threads", "1", "--backend", "ours"]) == 0  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(capsys.readouterr().out)
    ours = summary["backends"]["posenet"]
    assert 0.0 <= ours["lspet"]["pck02"] <= 1.0 and 0.0 <= ours["lspet"]["pck02_labelled_box"] <= 1.0
    assert ours["lspet"]["latency_ms_median"] > 0 and ours["synth_heldout"]["renders"] == 2
    assert (out / "per_joint_pck.csv").read_text().startswith("joint,posenet")
    assert (out / "pck_per_joint.png").stat().st_size > 1000


def test_evaluate_blazepose_backend_on_renders(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--backend blazepose`` measures the shipped BlazePose skeleton network on held-out renders (the wiring:
    these tiny stick-figure renders are not judged)."""
    _render_shard(tmp_path / "synth", n=2)
    out = tmp_path / "eval"
    assert main(["evaluate", "--synth", str(tmp_path / "synth"), "--backend", "blazepose", "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)["backends"]["blazepose"]["synth_heldout"]
    assert res["renders"] == 2 and 0.0 <= res["detected"] <= 1.0 and 0.0 <= res["pck02_2d"] <= 1.0


def test_evaluate_refuses_one_weights_file_for_several_backends(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["evaluate", "--synth", str(tmp_path), "--backend", "all", "--weights", "w.pt", "--out", str(tmp_path)])
    assert code == 2
    assert "--backend all measures several (blazepose, posenet, mediapipe)" in capsys.readouterr().err


class CountingBackend:
    """Finds a person only in images whose first pixel is non-zero; records the boxes it was given."""

    name = "counting"

    def __init__(self) -> None:
        self.boxes: list[object] = []

    def estimate(self, rgb: np.ndarray, box: object = None) -> PoseEstimate:
        self.boxes.append(box)
        if rgb[0, 0, 0] == 0:
            raise NoPersonDetected("nobody")
        kp = np.full((15, 2), float(rgb[0, 0, 0]))
        cam = normalise_root_relative(_camera_rest())
        return PoseEstimate(camera_to_body(cam), kp, np.ones(15), 1.0, cam)


def test_estimate_keypoints_counts_misses_as_infinite_keypoints() -> None:
    images = [np.full((8, 8, 3), v, np.uint8) for v in (5, 0, 7)]
    est = CountingBackend()
    run = evaluate.estimate_keypoints(est, iter(images))
    assert run.found.tolist() == [True, False, True] and run.detected == pytest.approx(2 / 3)
    assert np.all(run.keypoints_px[0] == 5.0) and np.all(np.isinf(run.keypoints_px[1]))
    assert run.estimates[1] is None and run.estimates[2] is not None
    assert run.estimate_s.shape == run.load_s.shape == (3,) and np.all(run.estimate_s >= 0)
    assert est.boxes == [None, None, None]
    boxes = [(0.0, 0.0, 8.0, 8.0), (1.0, 1.0, 7.0, 7.0), (2.0, 2.0, 6.0, 6.0)]
    evaluate.estimate_keypoints(est, images, boxes)
    assert est.boxes[3:] == boxes  # each image with its own box
    labels = np.full((3, 15, 2), 5.0)
    labels[:, J.LEFT_HIP] = 55.0  # torso 70.7 px, threshold 14 px: image 0 (5 px) hits, 1 misses, 2 (7 px) hits
    visible = np.ones((3, 15), bool)
    assert evaluate.pck02_lsp(run.keypoints_px, labels, visible) == pytest.approx((13 + 0 + 13) / 42)
    assert evaluate.estimate_keypoints(est, []).keypoints_px.shape == (0, 15, 2)
