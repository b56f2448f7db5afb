"""The torch adapter: the traced and frozen runner answers what the eager network answers."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest
import torch

from pose2robot.vision.model import PoseNetConfig
from pose2robot.vision.runtime import PoseNetRunner

from .conftest import trained_like


@pytest.mark.parametrize(
    "config", [PoseNetConfig(), PoseNetConfig(expand=6, blocks=(2, 3, 3, 4)), PoseNetConfig(input_size=96)]
)
def test_frozen_runner_equals_eager(config: PoseNetConfig) -> None:
    net = trained_like(config)  # non-trivial BatchNorm (freezing folds it)
    s = config.input_size
    crops = np.random.default_rng(0).integers(0, 256, (2, s, s, 3), dtype=np.uint8)
    with torch.no_grad():
        o = net(torch.from_numpy(crops).permute(0, 3, 1, 2).contiguous().float() / 255.0)
    got = PoseNetRunner(net, threads=1).run(crops)
    np.testing.assert_allclose(got.coords, o.coords_2d.numpy(), atol=1e-4)
    np.testing.assert_allclose(got.joints_3d, o.joints_3d.numpy(), atol=1e-4)
    np.testing.assert_allclose(got.confidence, torch.sigmoid(o.confidence_logits).numpy(), atol=1e-4)
    np.testing.assert_allclose(got.person, torch.sigmoid(o.person_logit).numpy(), atol=1e-4)


def test_frozen_lifter_equals_eager() -> None:
    from pose2robot.vision.lifter import Lifter, LifterConfig, normalise_2d
    from pose2robot.vision.runtime import LifterRunner

    torch.manual_seed(0)
    lifter = Lifter(LifterConfig(width=64)).eval()
    state = {"model": lifter.state_dict(), "model_config": asdict(lifter.config)}
    kp = np.random.default_rng(1).uniform(0, 200, (15, 2))
    with torch.no_grad():
        eager = lifter(torch.from_numpy(normalise_2d(kp)[None].astype(np.float32)))[0].numpy()
    np.testing.assert_allclose(LifterRunner(state).run(kp), eager, atol=1e-5)
    np.testing.assert_allclose(LifterRunner(state, freeze=False).run(kp), eager, atol=1e-6)


# ---- issue 13 item 11: the frozen modules are cached, not re-traced at every start ---------------------


def _state(config: PoseNetConfig, seed: int = 0) -> dict:
    net = trained_like(config, seed)
    return {"model": net.state_dict(), "model_config": asdict(config)}


@pytest.fixture
def cache(tmp_path, monkeypatch: pytest.MonkeyPatch):  # noqa: ANN001, ANN201 - pytest fixtures
    monkeypatch.setenv("POSE2ROBOT_CACHE_DIR", str(tmp_path))
    return tmp_path / "torchscript"


def _crops(s: int) -> np.ndarray:
    return np.random.default_rng(3).integers(0, 256, (2, s, s, 3), dtype=np.uint8)


def test_a_cached_runner_answers_what_a_freshly_frozen_one_does(cache, monkeypatch: pytest.MonkeyPatch) -> None:
    from pose2robot.vision import runtime

    config = PoseNetConfig(input_size=96)
    state = _state(config)
    fresh = PoseNetRunner(trained_like(config), threads=1).run(_crops(96))
    first = PoseNetRunner.from_state(state, threads=1).run(_crops(96))  # traces, writes the cache
    assert len(list(cache.glob("posenet-*.pt"))) == 1

    def no_tracing(*_: object) -> None:
        raise AssertionError("traced again although the frozen module is cached")

    monkeypatch.setattr(runtime, "_freeze", no_tracing)
    second = PoseNetRunner.from_state(state, threads=1).run(_crops(96))  # loads it
    for got in (first, second):
        for field in ("coords", "joints_3d", "confidence", "person"):
            np.testing.assert_array_equal(getattr(got, field), getattr(fresh, field))


def test_other_weights_get_their_own_entry_and_a_bad_entry_is_rebuilt(cache) -> None:
    config = PoseNetConfig(input_size=96)
    a, b = _state(config, seed=0), _state(config, seed=1)
    PoseNetRunner.from_state(a, threads=1)
    PoseNetRunner.from_state(b, threads=1)
    entries = sorted(cache.glob("posenet-*.pt"))
    assert len(entries) == 2
    for entry in entries:
        entry.write_bytes(b"not a TorchScript archive")
    got = PoseNetRunner.from_state(a, threads=1).run(_crops(96))
    want = PoseNetRunner(trained_like(config, 0), threads=1).run(_crops(96))
    np.testing.assert_array_equal(got.joints_3d, want.joints_3d)
    assert (
        entries[0].read_bytes() != b"not a TorchScript archive"
        or entries[1].read_bytes() != b"not a TorchScript archive"
    )


def test_an_unwritable_cache_only_costs_the_trace(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:  # noqa: ANN001
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("POSE2ROBOT_CACHE_DIR", str(blocker))
    config = PoseNetConfig(input_size=96)
    got = PoseNetRunner.from_state(_state(config), threads=1).run(_crops(96))
    np.testing.assert_array_equal(got.coords, PoseNetRunner(trained_like(config), threads=1).run(_crops(96)).coords)


@pytest.mark.parametrize("engine", ["torch", "onnxruntime"])
def test_the_blazepose_estimator_caches_its_three_modules(cache, monkeypatch: pytest.MonkeyPatch, engine: str) -> None:
    """The shipped BlazePose skeleton network and its person detector are frozen (torch) or exported to ONNX
    (onnxruntime, the default) once, the fallback finder frozen once; the next estimator loads them (no
    tracing, no export) and answers exactly what the first one did."""
    from pathlib import Path

    import torch

    from pose2robot.vision import runtime
    from pose2robot.vision.estimator import make_estimator
    from pose2robot.vision.image_io import read_image

    rgb = read_image(Path(__file__).parents[1] / "data" / "vision" / "person_b.png")
    with make_estimator("blazepose", engine=engine) as est:
        first = est.estimate(rgb)
    kinds = sorted(p.name.rsplit("-", 1)[0] for p in cache.glob("*.pt"))  # kind-<weights digest>.pt
    exported = sorted(p.name.rsplit("-", 1)[0] for p in cache.with_name("onnx").glob("*.onnx"))
    if engine == "torch":
        assert kinds == ["blazepose-detector", "blazepose-skeleton", "posenet"] and exported == []
    else:
        assert kinds == ["posenet"] and exported == ["blazepose-detector", "blazepose-skeleton"]

    def no_tracing(*_: object, **__: object) -> None:
        raise AssertionError("traced or exported again although the module is cached")

    monkeypatch.setattr(runtime, "_freeze", no_tracing)
    monkeypatch.setattr(torch.onnx, "export", no_tracing)
    with make_estimator("blazepose", engine=engine) as est:
        second = est.estimate(rgb)
    np.testing.assert_array_equal(second.keypoints_2d_px, first.keypoints_2d_px)
    np.testing.assert_array_equal(second.joints_body_m, first.joints_body_m)


def test_a_bad_onnx_cache_entry_is_exported_again(cache) -> None:
    """A truncated or foreign ``.onnx`` cache entry is replaced by a fresh export, with the same answer."""
    from pose2robot.vision.blazepose.detector import PersonDetector

    inputs = _crops(224)
    want = PersonDetector(engine="onnxruntime").raw(inputs)
    (entry,) = cache.with_name("onnx").glob("blazepose-detector-*.onnx")
    entry.write_bytes(b"not an ONNX model")
    got = PersonDetector(engine="onnxruntime").raw(inputs)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)
    assert entry.read_bytes() != b"not an ONNX model"


def test_onnx_cached_exports_once_and_survives_an_unwritable_cache(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:  # noqa: ANN001
    from pose2robot.vision.runtime import onnx_cached

    calls = []

    def export() -> bytes:
        calls.append(1)
        return b"model bytes"

    def open_model(data: bytes) -> str:
        if data != b"model bytes":
            raise RuntimeError("not a model")
        return "session"

    monkeypatch.setenv("POSE2ROBOT_CACHE_DIR", str(tmp_path / "cache"))
    state = {"w": np.arange(3)}
    assert onnx_cached("k", state, export, open_model) == "session"
    assert onnx_cached("k", state, export, open_model) == "session" and len(calls) == 1
    (entry,) = (tmp_path / "cache" / "onnx").glob("k-*.onnx")
    entry.write_bytes(b"truncated")  # an entry the model cannot be opened from is exported again
    assert onnx_cached("k", state, export, open_model) == "session" and len(calls) == 2
    assert entry.read_bytes() == b"model bytes"
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("POSE2ROBOT_CACHE_DIR", str(blocker))
    assert onnx_cached("k", state, export, open_model) == "session" and len(calls) == 3
