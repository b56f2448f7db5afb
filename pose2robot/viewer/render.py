"""Render a :class:`~pose2robot.viewer.scene.Scene` to an RGB picture on the CPU (no browser, no GPU).

Meshes go through the project's painter's-algorithm rasteriser (``vision/synth/raster.py``) seen from
the scene's camera view (``look_at(eye, target)``, pinhole, ``fov_deg`` vertical field of view); each
pixel gets its node's colour times the Lambert shade. Mesh opacity is ignored (meshes are opaque), so
lines and points are drawn on top afterwards (OpenCV, anti-aliased) and stay visible inside the
twins, like the semi-transparent meshcat view. Points behind the camera are skipped.
"""

from __future__ import annotations

import cv2
import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.viewer.scene import LineNode, MeshNode, PointsNode, Scene
from pose2robot.vision.synth.camera import PinholeCamera, intrinsics, look_at
from pose2robot.vision.synth.raster import Mesh, rasterise

BACKGROUND_RGB = (245, 245, 248)
_NEAR_M = 0.05


def scene_camera(scene: Scene, width: int, height: int, fov_deg: float = 60.0) -> PinholeCamera:
    """Pinhole camera of the scene's view with a vertical field of view ``fov_deg``."""
    if not (width >= 16 and height >= 16 and 1.0 <= fov_deg <= 150.0):
        raise InvalidInput(f"render size must be >= 16x16 and fov in [1, 150] deg, got {width}x{height}, {fov_deg}")
    focal = 0.5 * height / np.tan(np.radians(fov_deg) / 2.0)
    return PinholeCamera(
        intrinsics(focal, width, height), look_at(scene.camera.eye, scene.camera.target), width, height
    )


def _draw_segments(img: np.ndarray, cam: PinholeCamera, seg_world: np.ndarray, colour: tuple, width: int) -> None:
    p_cam = cam.world_to_camera(seg_world.reshape(-1, 3)).reshape(seg_world.shape)
    for a, b in p_cam:
        if min(a[2], b[2]) <= _NEAR_M:
            continue
        ua, ub = cam.project_camera(np.stack([a, b]))
        pa, pb = (tuple(np.round(u * 16).astype(int)) for u in (ua, ub))
        cv2.line(img, pa, pb, colour, width, cv2.LINE_AA, shift=4)


def render_scene(
    scene: Scene,
    width: int = 800,
    height: int = 600,
    fov_deg: float = 60.0,
    light_dir_camera: tuple[float, float, float] = (0.3, 0.6, 1.0),
) -> np.ndarray:
    """(height, width, 3) uint8 RGB picture of the scene."""
    cam = scene_camera(scene, width, height, fov_deg)
    meshes = scene.meshes()
    parts = [Mesh(cam.world_to_camera(m.world_vertices()), m.faces) for m in meshes]
    raster = rasterise(parts, cam.K, width, height, np.asarray(light_dir_camera))
    colours = np.array([m.rgb for m in meshes] + [(0.0, 0.0, 0.0)], dtype=np.float32) * 255.0
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = BACKGROUND_RGB
    mask = raster.mask
    img[mask] = np.clip(colours[raster.part[mask]] * raster.shade[mask, None], 0, 255).astype(np.uint8)
    for node in scene.nodes:
        rgb = tuple(int(round(255 * c)) for c in node.rgb)
        if isinstance(node, LineNode):
            _draw_segments(img, cam, node.segments(), rgb, max(1, int(round(node.width_px))))
        elif isinstance(node, PointsNode):
            p_cam = cam.world_to_camera(node.points)
            front = p_cam[:, 2] > _NEAR_M
            radius = np.maximum(2, np.round(node.size_m * cam.K[0, 0] / (2 * p_cam[front, 2]))).astype(int)
            for uv, r in zip(cam.project_camera(p_cam[front]), radius, strict=True):
                cv2.circle(img, tuple(np.round(uv).astype(int)), int(r), rgb, -1, cv2.LINE_AA)
    return img


def mesh_count(scene: Scene) -> int:
    """Number of triangles the renderer draws (for timing figures)."""
    return sum(len(m.faces) for m in scene.nodes if isinstance(m, MeshNode))
