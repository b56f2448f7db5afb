"""A 3D scene as plain data: meshes, line sets, point sets and one camera view, in the viewer's world frame.

Nothing here knows meshcat, a browser or matplotlib; adapters lower a :class:`Scene` at the last step
(``meshcat_view.py`` to meshcat commands and a static HTML page, ``render.py`` to an RGB picture).

World frame: the YuMi twin's ``yumi_body`` frame moved onto a table (x forward = where robot and person
face, y to the robot's left, z up; metres), placed by ``build.Layout``. Every node has a unique slash path
(``"human/left_forearm"``) that adapters use as its name.

* :class:`MeshNode` — triangles ``vertices`` (V, 3) in the node's own frame, ``faces`` (F, 3) int, placed
  by ``T_world_node`` (4, 4, rigid or a similarity). World vertices: ``(T @ [v, 1])[:3]``.
* :class:`LineNode` — ``points`` (N, 3) in the world frame; a strip through all points (``strip=True``)
  or separate segments ``points[2k] -> points[2k+1]``.
* :class:`PointsNode` — ``points`` (N, 3) in the world frame, drawn as dots of ``size_m``.
* :class:`CameraView` — ``eye`` and ``target`` (3,) world points: where the default view looks from / at.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pose2robot.errors import InvalidInput

RGB = tuple[float, float, float]


def _frozen(name: str, value: Any, shape_tail: tuple[int, ...], dtype: type) -> np.ndarray:
    arr: np.ndarray = np.array(value, dtype=dtype)
    if arr.ndim != len(shape_tail) + 1 or arr.shape[1:] != shape_tail:
        raise InvalidInput(f"{name} must have shape (N, {', '.join(map(str, shape_tail))}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} contains non-finite values")
    arr.setflags(write=False)
    return arr


def _check_rgb(path: str, rgb: RGB) -> None:
    if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
        raise InvalidInput(f"{path}: colour must be 3 values in [0, 1], got {rgb!r}")


@dataclass(frozen=True, eq=False)
class MeshNode:
    path: str
    vertices: np.ndarray
    faces: np.ndarray
    T_world_node: np.ndarray
    rgb: RGB = (0.8, 0.8, 0.8)
    opacity: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _frozen(f"{self.path} vertices", self.vertices, (3,), float))
        faces = _frozen(f"{self.path} faces", self.faces, (3,), np.int64)
        if faces.size and (faces.min() < 0 or faces.max() >= len(self.vertices)):
            raise InvalidInput(f"{self.path}: face indices must lie in [0, {len(self.vertices)})")
        object.__setattr__(self, "faces", faces)
        T = _frozen(f"{self.path} T_world_node", self.T_world_node, (4,), float)
        if T.shape != (4, 4):
            raise InvalidInput(f"{self.path}: T_world_node must be 4x4, got {T.shape}")
        object.__setattr__(self, "T_world_node", T)
        _check_rgb(self.path, self.rgb)

    def world_vertices(self) -> np.ndarray:
        """(V, 3) vertices in the world frame."""
        return self.vertices @ self.T_world_node[:3, :3].T + self.T_world_node[:3, 3]


@dataclass(frozen=True, eq=False)
class LineNode:
    path: str
    points: np.ndarray
    rgb: RGB = (0.0, 0.0, 0.0)
    strip: bool = True
    width_px: float = 2.0

    def __post_init__(self) -> None:
        pts = _frozen(f"{self.path} points", self.points, (3,), float)
        if len(pts) < 2 or (not self.strip and len(pts) % 2):
            raise InvalidInput(f"{self.path}: a line needs >= 2 points (an even number for segments), got {len(pts)}")
        object.__setattr__(self, "points", pts)
        _check_rgb(self.path, self.rgb)

    def segments(self) -> np.ndarray:
        """(S, 2, 3) the drawn segments, whether a strip or separate pairs."""
        if self.strip:
            return np.stack([self.points[:-1], self.points[1:]], axis=1)
        return self.points.reshape(-1, 2, 3)


@dataclass(frozen=True, eq=False)
class PointsNode:
    path: str
    points: np.ndarray
    rgb: RGB = (0.0, 0.0, 0.0)
    size_m: float = 0.02

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", _frozen(f"{self.path} points", self.points, (3,), float))
        _check_rgb(self.path, self.rgb)


@dataclass(frozen=True, eq=False)
class CameraView:
    eye: np.ndarray
    target: np.ndarray

    def __post_init__(self) -> None:
        eye, target = (np.array(v, dtype=float).reshape(3) for v in (self.eye, self.target))
        if np.linalg.norm(eye - target) < 1e-6:
            raise InvalidInput("camera eye and target coincide")
        object.__setattr__(self, "eye", eye)
        object.__setattr__(self, "target", target)


Node = MeshNode | LineNode | PointsNode


@dataclass(frozen=True, eq=False)
class Scene:
    """Nodes (unique paths) and the default camera view. ``info``: plain facts shown beside the scene
    (e.g. accuracy figures), JSON-serialisable."""

    nodes: tuple[Node, ...]
    camera: CameraView
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        paths = [n.path for n in self.nodes]
        dup = sorted({p for p in paths if paths.count(p) > 1})
        if dup:
            raise InvalidInput(f"scene node paths must be unique; repeated: {dup}")
        bad = [p for p in paths if not p or p.startswith("/") or p.endswith("/") or "//" in p]
        if bad:
            raise InvalidInput(f"scene node paths must be relative slash paths like 'human/torso', got {bad}")

    def node(self, path: str) -> Node:
        for n in self.nodes:
            if n.path == path:
                return n
        raise KeyError(path)

    def under(self, prefix: str) -> list[Node]:
        """Nodes whose path starts with ``prefix + "/"``."""
        return [n for n in self.nodes if n.path.startswith(prefix.rstrip("/") + "/")]

    def meshes(self) -> list[MeshNode]:
        return [n for n in self.nodes if isinstance(n, MeshNode)]

    def bounds(self) -> np.ndarray:
        """(2, 3) world-frame min and max corner over all mesh vertices, lines and points."""
        pts = [m.world_vertices() for m in self.meshes()]
        pts += [n.points for n in self.nodes if not isinstance(n, MeshNode)]
        allp = np.concatenate(pts) if pts else np.zeros((1, 3))
        return np.stack([allp.min(axis=0), allp.max(axis=0)])
