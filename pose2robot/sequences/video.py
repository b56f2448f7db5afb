"""A video file or an image folder as a frame source, through the vision stage in tracking mode.

Frames are read with OpenCV (``cv2.VideoCapture`` for a file; sorted ``*.jpg/*.jpeg/*.png`` for a folder,
at ``fps``). Tracking: the person's box for frame k is the box around frame k-1's keypoints, enlarged by
``box_margin`` (``estimate(rgb, box=...)`` skips the finder pass); the finder runs again (``box=None``) on the
first frame and whenever tracking is lost, i.e. the estimate with the box raised NoPersonDetected. A frame
in which nobody is found is yielded with ``p_m = None`` (counted in ``no_person``), never dropped.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from pose2robot.errors import InvalidInput, NoPersonDetected
from pose2robot.sequences.frames import Frame, SourceBase

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


def _images(path: Path, fps: float) -> tuple[Iterator[np.ndarray], float]:
    import cv2  # the adapter's only import of OpenCV

    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise InvalidInput(f"image folder {path} holds no {'/'.join(IMAGE_SUFFIXES)} files")

        def read_files() -> Iterator[np.ndarray]:
            for f in files:
                bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
                if bgr is None:
                    raise InvalidInput(f"{f} is not a readable image")
                yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

        return read_files(), fps
    if not path.is_file():
        raise InvalidInput(f"video {path} does not exist (give a video file or a folder of images)")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise InvalidInput(f"{path} cannot be opened as a video by OpenCV")
    file_fps = cap.get(cv2.CAP_PROP_FPS) or fps

    def read_video() -> Iterator[np.ndarray]:
        try:
            while True:
                ok, bgr = cap.read()
                if not ok:
                    return
                yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        finally:
            cap.release()

    return read_video(), float(file_fps)


class VideoSource(SourceBase):
    """``estimator``: anything with ``estimate(rgb, box=None) -> PoseEstimate`` (the composition root builds
    it). ``tracking=False`` runs the finder on every frame (for the with/without comparison)."""

    def __init__(self, path: str | Path, estimator, *, fps: float = 30.0, tracking: bool = True,
                 box_margin: float = 0.15) -> None:  # fmt: skip  # noqa: ANN001 - vision Estimator protocol
        self.path = Path(path)
        self.estimator, self.tracking, self.box_margin = estimator, tracking, box_margin
        self._frames, self.fps = _images(self.path, fps)
        self.frame_time_s = 1.0 / self.fps
        self.name = f"video:{self.path.name}"
        self.finder_runs = 0
        self.no_person = 0

    def _box(self, keypoints_px: np.ndarray, shape: tuple[int, ...]) -> tuple[float, float, float, float]:
        lo, hi = keypoints_px.min(axis=0), keypoints_px.max(axis=0)
        pad = self.box_margin * (hi - lo).max()
        h, w = shape[:2]
        return (max(lo[0] - pad, 0.0), max(lo[1] - pad, 0.0), min(hi[0] + pad, w - 1.0), min(hi[1] + pad, h - 1.0))

    def __iter__(self) -> Iterator[Frame]:
        box = None
        for k, rgb in enumerate(self._frames):
            received = time.perf_counter()
            estimate = None
            if box is not None:
                try:
                    estimate = self.estimator.estimate(rgb, box=box)
                except NoPersonDetected:
                    box = None  # tracking lost: find the person again
            if estimate is None:
                self.finder_runs += 1
                try:
                    estimate = self.estimator.estimate(rgb)
                except NoPersonDetected:
                    estimate = None
            if estimate is None:
                self.no_person += 1
                yield Frame(k, k * self.frame_time_s, None, received)
                continue
            box = self._box(estimate.keypoints_2d_px, rgb.shape) if self.tracking else None
            yield Frame(k, k * self.frame_time_s, estimate.joints_body_m, received)
