"""CPU render of a scene: size, where things land in the picture, empty scenes, bad sizes."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.pipeline import Pipeline
from pose2robot.viewer.build import build_scene
from pose2robot.viewer.render import BACKGROUND_RGB, render_scene, scene_camera
from pose2robot.viewer.scene import Scene

from .conftest import random_skeleton


@pytest.fixture(scope="module")
def scene() -> Scene:
    return build_scene(Pipeline().from_skeleton(random_skeleton(7, 0.3)))


def _is_background(img: np.ndarray) -> np.ndarray:
    return np.all(img == BACKGROUND_RGB, axis=-1)


def test_empty_scene_is_background(scene) -> None:
    img = render_scene(Scene((), scene.camera), 64, 48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and _is_background(img).all()


def test_meshes_land_where_the_camera_projects_them(scene) -> None:
    w, h = 320, 240
    cam = scene_camera(scene, w, h)
    meshes_only = Scene(tuple(scene.meshes()), scene.camera)
    img = render_scene(meshes_only, w, h)
    for path in ("human/torso", "robot/yumi_body", "robot/table"):
        centre = scene.node(path).world_vertices().mean(axis=0)
        u, v = np.round(cam.project(centre)).astype(int)
        assert 0 <= u < w and 0 <= v < h
        assert not _is_background(img[v, u]), path
    assert 0.05 < 1.0 - _is_background(img).mean() < 0.8


def test_overlays_are_drawn_on_top(scene) -> None:
    """A curve's colour shows at its projected sample points even inside the (opaque) human twin."""
    w, h = 320, 240
    img = render_scene(scene, w, h)
    node = scene.node("curves/human/left_samples")
    uv = np.round(scene_camera(scene, w, h).project(node.points)).astype(int)
    colour = np.array([round(255 * c) for c in node.rgb])
    hits = [np.abs(img[v, u].astype(int) - colour).sum() < 60 for u, v in uv if 0 <= u < w and 0 <= v < h]
    assert hits and np.mean(hits) > 0.5


@pytest.mark.parametrize("args", [(8, 8, 60.0), (100, 100, 0.0), (100, 100, 170.0)])
def test_bad_render_settings(scene, args) -> None:
    with pytest.raises(InvalidInput):
        render_scene(scene, *args)
