"""Report pictures are valid PNGs of the expected sizes; keypoints are drawn where they are."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from pose2robot.pipeline import Pipeline
from pose2robot.reports.evaluation import evaluate
from pose2robot.reports.figures import curves_figure, input_picture, twins_picture
from pose2robot.viewer.build import build_scene

from .conftest import twin_pose_skeleton


def _png(data: bytes) -> Image.Image:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    Image.open(io.BytesIO(data)).verify()
    return Image.open(io.BytesIO(data))


@pytest.mark.parametrize("with_gt", [False, True])
def test_curves_figure(with_gt) -> None:
    p = twin_pose_skeleton(3)
    tr = Pipeline().from_skeleton(p)
    img = _png(curves_figure(evaluate(tr, p if with_gt else None)))
    assert img.format == "PNG" and img.size[0] > 500 and img.size[1] > 500


def test_twins_picture_size() -> None:
    scene = build_scene(Pipeline().from_skeleton(twin_pose_skeleton(1)))
    assert _png(twins_picture(scene, 320, 240)).size == (320, 240)


def test_input_picture_thumbnail_and_keypoints() -> None:
    rgb = np.zeros((300, 400, 3), dtype=np.uint8)
    kp = np.tile([[200.0, 150.0]], (15, 1))
    kp[1] = [50.0, 40.0]
    full = np.asarray(_png(input_picture(rgb, kp)).convert("RGB"))
    assert full.shape == (300, 400, 3)
    assert full[150, 200].any() and full[40, 50].any() and not full[280, 380].any()
    thumb = np.asarray(_png(input_picture(rgb, kp, max_side=160)).convert("RGB"))
    assert thumb.shape == (120, 160, 3)
    assert thumb[60, 80].any() and thumb[16, 20].any()  # keypoints scaled with the picture
    assert not np.asarray(_png(input_picture(rgb, None)).convert("RGB")).any()


def _content_bounds(png: bytes) -> tuple[int, int, int, int, int, int]:
    """(top, bottom, left, right, height, width) of the pixels that differ from the background."""
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    drawn = np.any(np.abs(img - img[0, 0]) > 0, axis=2)
    rows, cols = np.where(drawn.any(axis=1))[0], np.where(drawn.any(axis=0))[0]
    return rows.min(), rows.max(), cols.min(), cols.max(), *drawn.shape


@pytest.mark.parametrize("arms_deg", [-180.0, 0.0], ids=["hands raised", "arms down"])
def test_the_twins_picture_shows_everything(arms_deg) -> None:
    """Issue 13 item 16: raised hands were cut off at the top of the twins picture. Every drawn pixel now
    lies inside the picture with a margin (the corner pixel is background), for raised and lowered arms."""
    from pose2robot.twins.human.manual import set_joints
    from pose2robot.twins.human.model import HumanTwin

    arms = {f"{side}_elbow": {"euler_deg": [0.0, arms_deg, 0.0]} for side in ("left", "right")}
    pose = set_joints(HumanTwin.default().rest_pose(), arms)
    scene = build_scene(Pipeline().from_twin(pose))
    top, bottom, left, right, h, w = _content_bounds(twins_picture(scene))
    assert top >= 4 and left >= 4 and bottom <= h - 5 and right <= w - 5
    assert bottom - top > 0.8 * h  # framed, not lost in the middle
