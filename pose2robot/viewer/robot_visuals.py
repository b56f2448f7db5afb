"""The YuMi twin's link visuals, read from the URDF's ``<visual>`` elements (mesh file, origin, colour).

Each :class:`LinkVisual` says: draw ``mesh`` (vertices in the visual frame, metres) at
``T_yumi_body_visual = T_yumi_body_link @ T_link_visual``, with ``T_yumi_body_link`` from
``YumiModel.fk(q14)`` and ``T_link_visual`` the visual's ``<origin xyz rpy>`` (URDF fixed-axis
roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll)). Mesh paths are relative to the URDF's folder.
The file is read by the shared URDF reader, :mod:`pose2robot.twins.urdf`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import cast

import numpy as np
import trimesh

from pose2robot.errors import InvalidInput
from pose2robot.resources import asset_path
from pose2robot.twins.urdf import DEFAULT_RGBA, parse_urdf

__all__ = [
    "DEFAULT_RGBA",
    "LinkVisual",
    "default_visuals",
    "load_visual_mesh",
    "parse_link_visuals",
    "robot_visuals",
]


@dataclass(frozen=True, eq=False)
class LinkVisual:
    link: str
    mesh_path: Path
    T_link_visual: np.ndarray  # (4, 4)
    rgba: tuple[float, float, float, float]
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


def parse_link_visuals(urdf_path: str | Path) -> tuple[LinkVisual, ...]:
    """Every mesh ``<visual>`` of every link, in file order (other geometry types are skipped)."""
    return tuple(LinkVisual(v.link, v.mesh_path, v.origin, v.rgba, v.scale) for v in parse_urdf(urdf_path).visuals)


@cache
def default_visuals() -> tuple[LinkVisual, ...]:
    """The shipped model's visuals (models/yumi/yumi.urdf)."""
    return parse_link_visuals(asset_path("models", "yumi", "yumi.urdf"))


@cache
def robot_visuals(robot: str) -> tuple[LinkVisual, ...]:
    """A shipped robot's visuals (``models/<robot>/<robot>.urdf``; robot = yumi, inmoov or nao)."""
    if robot not in ("yumi", "inmoov", "nao"):
        raise InvalidInput(f"robot must be one of ['yumi', 'inmoov', 'nao'], got {robot!r}")
    return parse_link_visuals(asset_path("models", robot, f"{robot}.urdf"))


@cache
def load_visual_mesh(mesh_path: Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """The visual's mesh (loaded once per process; do not modify the returned object)."""
    try:
        mesh = cast(trimesh.Trimesh, trimesh.load(mesh_path, force="mesh"))  # force="mesh": one Trimesh
    except (OSError, ValueError) as exc:
        raise InvalidInput(f"cannot load robot mesh {mesh_path}: {exc}") from exc
    if scale != (1.0, 1.0, 1.0):
        mesh = mesh.copy().apply_scale(scale)
    return mesh
