"""Pinhole camera: intrinsics ``K`` and extrinsics ``T_camera_world``; OpenCV camera axes.

Camera frame: x right, y down, z along the optical axis (away from the camera). A world point ``p_w``
maps to ``p_c = R p_w + t`` (``T_camera_world = [[R, t], [0, 1]]``) and to pixels
``(u, v) = (fx x / z + cx, fy y / z + cy)``; pixel ``i`` is centred on integer coordinate ``i`` (OpenCV).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """``K`` (3, 3) intrinsics in pixels, ``T_camera_world`` (4, 4) rigid transform, image ``width`` x
    ``height`` pixels."""

    K: np.ndarray
    T_camera_world: np.ndarray
    width: int
    height: int

    def __post_init__(self) -> None:
        k = np.asarray(self.K, dtype=float)
        t = np.asarray(self.T_camera_world, dtype=float)
        if k.shape != (3, 3) or k[0, 0] <= 0 or k[1, 1] <= 0:
            raise InvalidInput(f"K must be 3x3 with positive focal lengths, got {k.tolist()}")
        r = t[:3, :3]
        if t.shape != (4, 4) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise InvalidInput("T_camera_world must be a 4x4 rigid transform (proper rotation)")
        if self.width < 1 or self.height < 1:
            raise InvalidInput(f"image size must be positive, got {self.width}x{self.height}")
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "T_camera_world", t)

    @property
    def position_world(self) -> np.ndarray:
        """Camera centre (3,) in the world frame: ``-R^T t``."""
        return -self.T_camera_world[:3, :3].T @ self.T_camera_world[:3, 3]

    def world_to_camera(self, p_world: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (..., 3) camera-frame points (metres)."""
        return p_world @ self.T_camera_world[:3, :3].T + self.T_camera_world[:3, 3]

    def project_camera(self, p_camera: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points (z > 0) -> (..., 2) pixel coordinates."""
        z = np.maximum(p_camera[..., 2:3], 1e-9)
        return (p_camera[..., :2] / z) * np.diag(self.K)[:2] + self.K[:2, 2]

    def project(self, p_world: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (..., 2) pixels."""
        return self.project_camera(self.world_to_camera(p_world))

    def in_image(self, uv: np.ndarray) -> np.ndarray:
        """(..., 2) pixels -> bool: inside the image rectangle [-0.5, W - 0.5) x [-0.5, H - 0.5)."""
        return (
            (uv[..., 0] >= -0.5)
            & (uv[..., 0] < self.width - 0.5)
            & (uv[..., 1] >= -0.5)
            & (uv[..., 1] < self.height - 0.5)
        )


def intrinsics(focal_px: float, width: int, height: int, principal_offset_px=(0.0, 0.0)) -> np.ndarray:
    """K with square pixels, principal point at the image centre (+ offset)."""
    cx = (width - 1) / 2.0 + principal_offset_px[0]
    cy = (height - 1) / 2.0 + principal_offset_px[1]
    return np.array([[focal_px, 0.0, cx], [0.0, focal_px, cy], [0.0, 0.0, 1.0]])


def look_at(
    eye_world: np.ndarray, target_world: np.ndarray, up_world=(0.0, 0.0, 1.0), roll_rad: float = 0.0
) -> np.ndarray:
    """``T_camera_world`` of a camera at ``eye`` whose optical axis points at ``target``.

    Camera z = unit(target - eye); x = unit(z x up) (image right); y = z x x (image down); then a roll
    about z. Raises InvalidInput when the view direction is parallel to ``up``.
    """
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye_world, target_world, up_world))
    z = target - eye
    if np.linalg.norm(z) < 1e-9:
        raise InvalidInput("camera eye and target coincide")
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:
        raise InvalidInput("camera looks along the up vector; choose another up or target")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    x, y = c * x + s * y, -s * x + c * y
    r_camera_world = np.stack([x, y, z])  # rows: camera axes in world coordinates
    t = np.eye(4)
    t[:3, :3] = r_camera_world
    t[:3, 3] = -r_camera_world @ eye
    return t
