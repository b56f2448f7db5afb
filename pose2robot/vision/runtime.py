"""The torch adapter of the estimator: loads PoseNet weights and runs crops, numpy in and out.

Weights files are ``torch.save`` dicts with ``model`` (state dict) and ``model_config`` (PoseNetConfig
fields); ``weights/posenet.pt`` is the one shipped (PoseNet's training was removed in issue 12: it stays
frozen at these weights, whose provenance weights/README.md keeps). A shipped file may also hold
``finder``: a second network (its own ``model`` and ``model_config``) for the estimator's first, whole-image
pass; without it one network serves both passes. It may also hold ``lifter`` (:mod:`.lifter`: 2D keypoints
-> 3D), which then replaces the CNN's own 3D head, and ``crop_scale`` (the refine crop measured best for
its networks, the estimator's default). For speed the module is traced
and frozen (``torch.jit.freeze`` folds BatchNorm into the convolutions) and fed the crops as a channels-last
view of the uint8 NHWC batch (no copy to NCHW); outputs equal eager mode to float rounding. Measured on
this 2-core CPU, one thread, one 128 px crop: 2.4 ms for the 0.28 M network (3.5 ms with
``torch.jit.optimize_for_inference``, whose MKLDNN layout conversions cost more than they save at this
size; 4.7 ms eager), 3.2 ms for the grown 0.6 M one (4.4 ms).

Tracing and freezing cost ~1.6 s per network on that CPU, at every start. The frozen modules are therefore
cached (:func:`frozen_cached`): ``torch.jit.save`` writes each one to the user's cache folder
(``$POSE2ROBOT_CACHE_DIR``, else ``$XDG_CACHE_HOME/pose2robot``, else ``~/.cache/pose2robot``), named by a
SHA-256 of the weights (every tensor and the configuration) and the torch version, and a later start loads
it (~0.02 s). An unreadable or stale entry is rebuilt; an unwritable folder only costs the trace.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.lifter import load_lifter, normalise_2d
from pose2robot.vision.model import PoseNet, PoseNetConfig
from pose2robot.vision.weights_io import read_weights

log = logging.getLogger(__name__)
T = TypeVar("T")
R = TypeVar("R")
#: Parts a shipped weights file may carry besides ``model`` (module docstring).
OPTIONAL_PARTS = frozenset({"finder", "lifter"})


@dataclass(frozen=True)
class CropPrediction:
    """Network outputs for n crops: normalised ``coords`` (n, 15, 2), ``joints_3d`` (n, 15, 3) camera-aligned
    nominal-stature metres, ``confidence`` (n, 15) and ``person`` (n,) probabilities."""

    coords: np.ndarray
    joints_3d: np.ndarray
    confidence: np.ndarray
    person: np.ndarray


def posenet_from_state(state: dict, where: str = "weights") -> PoseNet:
    """PoseNet in eval mode from a dict with ``model`` (state dict) and ``model_config``."""
    try:
        model = PoseNet(PoseNetConfig.from_dict(state["model_config"]))
        model.load_state_dict(state["model"])
    except (KeyError, RuntimeError, TypeError, ValueError) as exc:
        raise Pose2RobotError(f"cannot load PoseNet weights from {where}: {exc}") from None
    return model.eval()


def load_posenet(path: Path | str) -> PoseNet:
    """The main PoseNet of a weights file or training checkpoint, in eval mode."""
    return posenet_from_state(read_weights(path), str(path))


class _Outputs(torch.nn.Module):
    def __init__(self, model: PoseNet) -> None:
        super().__init__()
        self.model = model

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        o = self.model(x)
        return o.coords_2d, o.joints_3d, torch.sigmoid(o.confidence_logits), torch.sigmoid(o.person_logit)


class PoseNetRunner:
    """Runs PoseNet on uint8 RGB crops of the model's input size; ``close()`` frees it."""

    def __init__(self, model: PoseNet, threads: int = 2, freeze: bool = True) -> None:
        wrapped = _Outputs(model).eval()
        example = torch.zeros(1, 3, model.config.input_size, model.config.input_size)
        self._start(_freeze(wrapped, example) if freeze else wrapped, model.config.input_size, threads)

    @classmethod
    def from_state(cls, state: dict, where: str = "weights", threads: int = 2) -> PoseNetRunner:
        """The runner of a weights dict (``model`` and ``model_config``), its frozen module from the cache
        when these weights were frozen before (:func:`frozen_cached`)."""
        try:
            size = PoseNetConfig.from_dict(state["model_config"]).input_size
        except (KeyError, TypeError, ValueError) as exc:
            raise Pose2RobotError(f"cannot load PoseNet weights from {where}: {exc}") from None
        example = torch.zeros(1, 3, size, size)
        fn = frozen_cached("posenet", state, lambda: _Outputs(posenet_from_state(state, where)).eval(), example)
        runner = cls.__new__(cls)
        runner._start(fn, size, threads)
        return runner

    def _start(self, fn: torch.nn.Module, input_size: int, threads: int) -> None:
        torch.set_num_threads(max(1, threads))
        self.input_size = input_size
        self._fn: torch.nn.Module | None = fn
        self.run(np.zeros((1, input_size, input_size, 3), np.uint8))  # warm up

    def run(self, crops: np.ndarray) -> CropPrediction:
        """(n, S, S, 3) uint8 RGB crops -> :class:`CropPrediction`."""
        if self._fn is None:
            raise Pose2RobotError("PoseNetRunner is closed")
        s = self.input_size
        if crops.ndim != 4 or crops.shape[1:] != (s, s, 3) or crops.dtype != np.uint8:
            raise ValueError(f"expected (n, {s}, {s}, 3) uint8 crops, got {crops.shape} {crops.dtype}")
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(crops)).permute(0, 3, 1, 2).float().div_(255.0)
            coords, j3, conf, person = self._fn(x)
        return CropPrediction(coords.numpy(), j3.numpy(), conf.numpy(), person.numpy())

    def close(self) -> None:
        self._fn = None


class _quiet_tracer:
    """Silence the tracer's warning about forward()'s shape check (the traced input has the checked shape)
    and torch's deprecation notice of jit.freeze."""

    def __enter__(self) -> None:
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        warnings.simplefilter("ignore", DeprecationWarning)  # jit.freeze: still the fastest CPU path here

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._ctx.__exit__(exc_type, exc, tb)


def _freeze(module: torch.nn.Module, example: torch.Tensor) -> torch.nn.Module:
    """``module`` traced on ``example`` and frozen (BatchNorm folded, weights constants)."""
    with torch.inference_mode(), _quiet_tracer():
        return torch.jit.freeze(torch.jit.trace(module, example))


#: Bump when the cached module's construction changes (what is traced, how it is frozen).
CACHE_FORMAT = 1


def _cache_dir() -> Path | None:
    """Where frozen modules are cached; None when ``$POSE2ROBOT_CACHE_DIR`` is empty (caching off)."""
    if "POSE2ROBOT_CACHE_DIR" in os.environ:
        given = os.environ["POSE2ROBOT_CACHE_DIR"]
        return Path(given) / "torchscript" if given else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pose2robot" / "torchscript"


def weights_digest(state: Any) -> str:
    """SHA-256 (hex) of a weights dict: every tensor's dtype, shape and bytes and every other value, with the
    torch version and :data:`CACHE_FORMAT` (a new torch may trace differently)."""
    h = hashlib.sha256(f"{torch.__version__}|{CACHE_FORMAT}".encode())

    def feed(v: Any) -> None:
        if isinstance(v, torch.Tensor):
            t = v.detach().cpu().contiguous()
            h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
            h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.float().numpy().tobytes())
        elif isinstance(v, dict):
            h.update(b"{")
            for k in sorted(v, key=str):
                h.update(json.dumps(str(k)).encode())
                feed(v[k])
            h.update(b"}")
        elif isinstance(v, list | tuple):
            h.update(b"[")
            for x in v:
                feed(x)
            h.update(b"]")
        else:
            h.update(json.dumps(v, sort_keys=True, default=repr).encode())

    feed(state)
    return h.hexdigest()


def _cached(
    kind: str,
    state: dict,
    where: tuple[str, str, str],
    build: Callable[[], T],
    load: Callable[[Path], T],
    save: Callable[[T, Path], None],
    load_errors: tuple[type[BaseException], ...],
) -> T:
    """``build()``, or its cached copy: the cache folder's sibling ``where[0]`` holds one entry per ``kind``
    and weights ``state`` (``kind-<digest>`` + suffix ``where[1]``; ``where[2]`` names it in the log). An
    entry ``load`` fails on (``load_errors``) is built again and replaced; one that cannot be written
    (atomically: a temporary file renamed over it) is logged, and it is built at every start."""
    folder_name, suffix, what = where
    base = _cache_dir()
    if base is None:
        return build()
    path = base.with_name(folder_name) / f"{kind}-{weights_digest(state)[:40]}{suffix}"
    started = time.perf_counter()
    if path.is_file():
        try:
            value = load(path)
            log.info("%s: %s loaded from the cache %s in %.3f s", kind, what, path, time.perf_counter() - started)
            return value
        except load_errors as exc:
            log.warning("%s: cache entry %s unusable (%s); rebuilding it", kind, path, exc)
    value = build()
    log.info("%s: %s built in %.2f s", kind, what, time.perf_counter() - started)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        save(value, tmp)
        tmp.replace(path)
    except (OSError, RuntimeError) as exc:
        log.info("%s: cannot cache the %s in %s (%s); it is built at every start", kind, what, path.parent, exc)
        with contextlib.suppress(OSError):
            tmp.unlink()
    return value


def frozen_cached(
    kind: str, state: dict, build: Callable[[], torch.nn.Module], example: torch.Tensor
) -> torch.nn.Module:
    """The frozen TorchScript module of ``build()`` (traced on ``example``), loaded from the cache when the
    same weights ``state`` were frozen before, else built and written there (module docstring)."""

    def load(path: Path) -> torch.nn.Module:
        with _quiet_tracer():  # torch's deprecation notice of jit.load / jit.save
            return torch.jit.load(str(path), map_location="cpu")

    def save(module: torch.nn.Module, path: Path) -> None:
        with _quiet_tracer():
            torch.jit.save(module, str(path))

    return _cached(kind, state, ("torchscript", ".pt", "frozen module"), lambda: _freeze(build(), example), load,
                   save, (RuntimeError, OSError, ValueError))  # fmt: skip


def onnx_cached(kind: str, state: dict, export: Callable[[], bytes], open_model: Callable[[bytes], R]) -> R:
    """``open_model`` of the ONNX model ``export()`` gives (bytes), the model read from the cache folder's
    sibling ``onnx/`` when the same weights ``state`` were exported before, else exported and written there;
    an entry ``open_model`` refuses (truncated, foreign) is exported again."""

    def opened(data: bytes) -> tuple[bytes, R]:
        return data, open_model(data)

    def save(value: tuple[bytes, R], path: Path) -> None:
        path.write_bytes(value[0])

    # onnxruntime's load errors are not one class (InvalidProtobuf, Fail, ...): any error rebuilds the entry
    return _cached(kind, state, ("onnx", ".onnx", "ONNX model"), lambda: opened(export()),
                   lambda path: opened(path.read_bytes()), save, (Exception,))[1]  # fmt: skip


def weights_parts(path: Path | str) -> frozenset[str]:
    """Which optional parts (``finder``, ``lifter``) the weights file carries."""
    return OPTIONAL_PARTS & set(read_weights(path))


class LifterRunner:
    """Runs a lifter (the ``lifter`` part of a weights file): (15, 2) keypoints in pixels -> (15, 3)
    root-relative camera-axis joints."""

    def __init__(self, state: dict, where: str = "weights", freeze: bool = True) -> None:
        try:
            model = load_lifter(state)
        except (KeyError, RuntimeError, TypeError) as exc:
            raise Pose2RobotError(f"cannot load the lifter from {where}: {exc}") from None
        self._model: torch.nn.Module = model
        if freeze:  # traced and frozen like PoseNet: no per-module Python dispatch (~0.1 ms of ~0.4 ms)
            self._model = frozen_cached("lifter", state, lambda: model, torch.zeros(1, 15, 2))

    def run(self, keypoints_px: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(normalise_2d(np.asarray(keypoints_px, np.float64))[None].astype(np.float32))
        with torch.inference_mode():
            return self._model(x)[0].numpy().astype(np.float64)
