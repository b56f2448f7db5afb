"""The static snapshot in a real browser (headless Chromium, WebGL in software): the twins appear."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pose2robot.pipeline import Pipeline
from pose2robot.viewer.build import build_scene
from pose2robot.viewer.meshcat_view import static_html
from pose2robot.viewer.render import scene_camera
from pose2robot.viewer.scene import Scene

from .browser import artifacts_dir, needs_chromium, screenshot
from .conftest import random_skeleton

pytestmark = [pytest.mark.browser, needs_chromium]


def _shot(scene: Scene, name: str) -> np.ndarray:
    out = artifacts_dir()
    page = out / f"{name}.html"
    page.write_text(static_html(scene), encoding="utf-8")
    return np.asarray(Image.open(screenshot(page, out / f"{name}.png")).convert("RGB"), dtype=int)


def test_twins_appear_in_chromium() -> None:
    scene = build_scene(Pipeline().from_skeleton(random_skeleton(4, 0.3)))
    full = _shot(scene, "viewer_scene")
    human = _shot(
        Scene(tuple(n for n in scene.nodes if not n.path.startswith("robot/")), scene.camera), "viewer_human_only"
    )
    empty = _shot(Scene((), scene.camera), "viewer_empty")
    robot_px = np.abs(full - human).sum(axis=2) > 30  # where the robot (and its table) is drawn
    human_px = np.abs(human - empty).sum(axis=2) > 30  # where the human twin and overlays are drawn
    h, w = robot_px.shape
    assert robot_px.mean() > 0.03 and human_px.mean() > 0.03
    # human on the left of the picture, robot on the right (human at the robot's right, camera in front)
    xs_h, xs_r = np.nonzero(human_px)[1], np.nonzero(robot_px)[1]
    assert np.median(xs_h) < w / 2 < np.median(xs_r)
    # and roughly where our own pinhole model of the same camera puts them (meshcat fov 75 deg)
    cam = scene_camera(scene, w, h, fov_deg=75.0)
    u_pelvis = cam.project(scene.node("skeleton/joints").points[0])[0]
    assert abs(np.median(xs_h) - u_pelvis) < 0.1 * w
