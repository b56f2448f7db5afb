"""What every pose-estimation backend offers (ours, MediaPipe): the :class:`Estimator` protocol and the
context-manager lifecycle they share. Light (no torch): the pipeline and the service type against it, and
each backend module imports it without importing the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from pose2robot.vision.image_io import read_image
from pose2robot.vision.result import PoseEstimate

#: Side of the refine crop / of MediaPipe's crop as a multiple of the person's box (the default of
#: ``PoseEstimator``, which a weights file may override with its own measured ``crop_scale``).
CROP_SCALE = 1.5

#: The shipped weights of our PoseNet backend (weights/), also the person finder of the BlazePose backend.
WEIGHTS_FILE = "posenet.pt"


class Estimator(Protocol):
    """What every backend offers (ours, MediaPipe)."""

    name: str

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate: ...

    def close(self) -> None: ...


class _Lifecycle:
    """Context-manager boilerplate shared by the backends."""

    def __enter__(self):  # noqa: ANN204
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def estimate(self, rgb: np.ndarray, box: Sequence[float] | None = None) -> PoseEstimate:  # pragma: no cover
        raise NotImplementedError

    def estimate_file(self, path: str | Path, box: Sequence[float] | None = None) -> PoseEstimate:
        """Decode ``path`` (InvalidImage on bad files) and estimate."""
        return self.estimate(read_image(path), box)
