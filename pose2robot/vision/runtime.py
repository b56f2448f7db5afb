"""The torch adapter of the estimator: loads PoseNet weights and runs crops, numpy in and out.

Weights files are ``torch.save`` dicts with ``model`` (state dict) and ``model_config`` (PoseNetConfig
fields); training checkpoints (``last.pt`` / ``best.pt``) have the same keys. A shipped file may also hold
``finder``: a second network (its own ``model`` and ``model_config``) for the estimator's first, whole-image
pass; without it one network serves both passes. It may also hold ``lifter`` (:mod:`.lifter`: 2D keypoints
-> 3D), which then replaces the CNN's own 3D head, and ``crop_scale`` (the refine crop measured best for
its networks, the estimator's default). For speed the module is traced
and frozen (``torch.jit.freeze`` folds BatchNorm into the convolutions) and fed the crops as a channels-last
view of the uint8 NHWC batch (no copy to NCHW); outputs equal eager mode to float rounding. Measured on
this 2-core CPU, one thread, one 128 px crop: 2.4 ms for the 0.28 M network (3.5 ms with
``torch.jit.optimize_for_inference``, whose MKLDNN layout conversions cost more than they save at this
size; 4.7 ms eager), 3.2 ms for the grown 0.6 M one (4.4 ms).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import numpy as np
import torch

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.lifter import load_lifter, normalise_2d
from pose2robot.vision.model import PoseNet, PoseNetConfig
from pose2robot.vision.weights_io import read_weights

log = logging.getLogger(__name__)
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
        torch.set_num_threads(max(1, threads))
        self.input_size = model.config.input_size
        wrapped = _Outputs(model).eval()
        example = torch.zeros(1, 3, self.input_size, self.input_size)
        self._fn: torch.nn.Module | None = wrapped
        if freeze:
            with torch.inference_mode(), _quiet_tracer():
                self._fn = torch.jit.freeze(torch.jit.trace(wrapped, example))
        self.run(np.zeros((1, self.input_size, self.input_size, 3), np.uint8))  # warm up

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
            with torch.inference_mode(), _quiet_tracer():
                self._model = torch.jit.freeze(torch.jit.trace(model, torch.zeros(1, 15, 2)))

    def run(self, keypoints_px: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(normalise_2d(np.asarray(keypoints_px, np.float64))[None].astype(np.float32))
        with torch.inference_mode():
            return self._model(x)[0].numpy().astype(np.float64)


def _shippable(checkpoint: Path | str) -> dict:
    state = read_weights(checkpoint)
    return {
        "model": {k: v.contiguous() for k, v in state["model"].items()},
        "model_config": state["model_config"],
        "step": state.get("step"),
        "train_config": state.get("train_config"),
    }


def export_weights(
    checkpoint: Path | str,
    out: Path | str,
    note: str = "",
    finder: Path | str | None = None,
    lifter: Path | str | None = None,
    crop_scale: float | None = None,
) -> dict:
    """Write the shippable weights (state dict + config + provenance, no optimizer) from a checkpoint;
    ``finder``: the checkpoint of a separate first-pass network, ``lifter``: a ``lifter.pt``, to ship
    beside it; ``crop_scale``: the refine crop (x the found person box) measured best for these networks
    (the estimator's default when given)."""
    if crop_scale is not None and not 1.0 < crop_scale <= 4.0:
        raise ValueError(f"crop_scale must be in (1, 4], got {crop_scale}")
    shipped = {**_shippable(checkpoint), "note": note}
    if crop_scale is not None:
        shipped["crop_scale"] = float(crop_scale)
    if finder is not None:
        shipped["finder"] = _shippable(finder)
    if lifter is not None:
        shipped["lifter"] = read_weights(lifter)
    tmp = Path(out).with_suffix(".tmp")
    torch.save(shipped, tmp)
    tmp.replace(out)
    return shipped
