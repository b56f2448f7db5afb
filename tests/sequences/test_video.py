"""The video / image-folder source: frame order, tracking boxes, lost tracking, frames without a person."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import InvalidInput, NoPersonDetected
from pose2robot.sequences.video import VideoSource
from pose2robot.twins.human.model import HumanTwin
from pose2robot.vision.result import PoseEstimate

VISION = Path(__file__).resolve().parents[1] / "data" / "vision"


class _Estimator:
    """Finds a person in images wider than ``min_width`` px: a fixed skeleton and keypoints inside the
    image. With a box it "loses" the person when ``lose_at`` calls with a box have been made."""

    def __init__(self, lose_at: int | None = None) -> None:
        self.calls: list[tuple[tuple[int, ...], object]] = []
        self.lose_at = lose_at
        self.with_box = 0
        self._p, _ = HumanTwin.default().forward_kinematics(np.tile(np.eye(3), (15, 1, 1)))

    def estimate(self, rgb: np.ndarray, box=None) -> PoseEstimate:  # noqa: ANN001
        self.calls.append((rgb.shape, box))
        if float(rgb.std()) < 1.0:  # a blank image: nobody there
            raise NoPersonDetected("no person")
        if box is not None:
            self.with_box += 1
            if self.lose_at is not None and self.with_box == self.lose_at:
                raise NoPersonDetected("lost")
        h, w = rgb.shape[:2]
        kp = np.stack([np.linspace(0.3 * w, 0.7 * w, 15), np.linspace(0.2 * h, 0.8 * h, 15)], axis=1)
        return PoseEstimate(self._p, kp, np.ones(15), 0.9, self._p)


def _folder(tmp_path: Path, names: list[str]) -> Path:
    for i, name in enumerate(names):
        shutil.copy(VISION / name, tmp_path / f"{i:03d}_{name}")
    return tmp_path


def test_image_folder_in_order_with_tracking_and_a_frame_without_person(tmp_path: Path) -> None:
    folder = _folder(tmp_path, ["person_a.png", "person_b.png", "empty_grey.png", "person_c.png", "person_d.png"])
    est = _Estimator()
    with VideoSource(folder, est, fps=25.0) as src:
        frames = list(src)
    assert [f.index for f in frames] == [0, 1, 2, 3, 4]
    np.testing.assert_allclose([f.t_s for f in frames], np.arange(5) / 25.0)
    assert [f.p_m is None for f in frames] == [False, False, True, False, False]
    assert src.no_person == 1
    # frame 0: finder; 1: tracked (box); 2: the box fails, the finder fails -> no person; 3: finder again
    # (tracking reset); 4: tracked
    assert [b is not None for _, b in est.calls] == [False, True, True, False, False, True]
    assert src.finder_runs == 3
    x0, y0, x1, y1 = est.calls[1][1]
    h, w = est.calls[1][0][:2]
    assert 0 <= x0 < x1 <= w - 1 and 0 <= y0 < y1 <= h - 1


def test_without_tracking_the_finder_runs_every_frame(tmp_path: Path) -> None:
    folder = _folder(tmp_path, ["person_a.png", "person_b.png", "person_c.png"])
    est = _Estimator()
    frames = list(VideoSource(folder, est, tracking=False))
    assert len(frames) == 3 and all(b is None for _, b in est.calls) and len(est.calls) == 3


def test_lost_tracking_runs_the_finder_again(tmp_path: Path) -> None:
    folder = _folder(tmp_path, ["person_a.png", "person_b.png", "person_c.png", "person_d.png"])
    est = _Estimator(lose_at=2)
    src = VideoSource(folder, est)
    frames = list(src)
    assert all(f.p_m is not None for f in frames)
    assert [b is not None for _, b in est.calls] == [False, True, True, False, True]
    assert src.finder_runs == 2


def test_bad_paths_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="does not exist"):
        VideoSource(tmp_path / "missing.mp4", _Estimator())
    with pytest.raises(InvalidInput, match="holds no"):
        VideoSource(tmp_path, _Estimator())
    (tmp_path / "junk.mp4").write_bytes(b"not a video")
    with pytest.raises(InvalidInput, match="cannot be opened"):
        VideoSource(tmp_path / "junk.mp4", _Estimator())
