"""A small CPU triangle rasteriser (painter's algorithm with OpenCV) for low-poly body meshes.

Triangles are culled (behind the near plane, or back-facing: outward normal ``n`` with ``n · v0 >= 0``
for a camera at the origin), sorted far to near by mean depth and filled one by one with
``cv2.fillConvexPoly`` (4 fractional bits of sub-pixel precision) into one float image whose three
channels are Lambert shade, part index and mean depth, so one fill writes all three. Shade:
``ambient + (1 - ambient) · max(0, -n · l)`` with ``l`` the direction the light travels (camera frame).

Painter's order is exact for non-intersecting convex parts seen from outside; where limbs interpenetrate at
joints the nearer triangle wins, which is what a z-buffer would show up to the triangle size.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pose2robot.errors import InvalidInput

NEAR_M = 0.05
_SHIFT = 4
BACKGROUND = -1


@dataclass(frozen=True, eq=False)
class Mesh:
    """One rigid part: ``vertices`` (V, 3) in the camera frame (metres), ``faces`` (T, 3) counter-clockwise
    seen from outside (trimesh's convention)."""

    vertices: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True, eq=False)
class Raster:
    """``shade`` (H, W) float32 in [0, 1], ``part`` (H, W) int16 part index or -1, ``depth`` (H, W)
    float32 metres (inf where empty)."""

    shade: np.ndarray
    part: np.ndarray
    depth: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        return self.part != BACKGROUND


def _triangles(parts: list[Mesh]) -> tuple[np.ndarray, np.ndarray]:
    tris = [np.asarray(m.vertices, dtype=float)[np.asarray(m.faces)] for m in parts]
    ids = [np.full(len(t), i) for i, t in enumerate(tris)]
    if not tris:
        return np.zeros((0, 3, 3)), np.zeros(0, dtype=int)
    return np.concatenate(tris), np.concatenate(ids)


def rasterise(
    parts: list[Mesh],
    K: np.ndarray,
    width: int,
    height: int,
    light_dir_camera: np.ndarray,
    ambient: float = 0.35,
) -> Raster:
    """Render ``parts`` (camera frame) with intrinsics ``K`` into a :class:`Raster` of ``height x width``."""
    if not 0.0 <= ambient <= 1.0:
        raise InvalidInput(f"ambient must be in [0, 1], got {ambient}")
    tri, part_of = _triangles(parts)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    keep = (tri[:, :, 2].min(axis=1) > NEAR_M) & (np.einsum("ta,ta->t", normals, tri[:, 0]) < 0)
    tri, part_of, normals = tri[keep], part_of[keep], normals[keep]
    light = np.asarray(light_dir_camera, dtype=float)
    light = light / np.linalg.norm(light)
    shade = ambient + (1.0 - ambient) * np.clip(-normals @ light, 0.0, 1.0)
    depth = tri[:, :, 2].mean(axis=1)
    uv = tri[:, :, :2] / tri[:, :, 2:3] * np.diag(K)[:2] + K[:2, 2]
    pts = np.round(uv * (1 << _SHIFT)).astype(np.int32)
    canvas = np.empty((height, width, 3), dtype=np.float32)
    canvas[..., 0], canvas[..., 1], canvas[..., 2] = 0.0, BACKGROUND, np.inf
    for i in np.argsort(-depth, kind="stable"):
        cv2.fillConvexPoly(
            canvas,
            pts[i],
            (float(shade[i]), float(part_of[i]), float(depth[i])),
            lineType=cv2.LINE_8,
            shift=_SHIFT,
        )
    return Raster(canvas[..., 0].copy(), canvas[..., 1].astype(np.int16), canvas[..., 2].copy())
