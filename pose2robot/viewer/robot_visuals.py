"""The YuMi twin's link visuals, read from the URDF's ``<visual>`` elements (mesh file, origin, colour).

Each :class:`LinkVisual` says: draw ``mesh`` (vertices in the visual frame, metres) at
``T_yumi_body_visual = T_yumi_body_link @ T_link_visual``, with ``T_yumi_body_link`` from
``YumiModel.fk(q14)`` and ``T_link_visual`` the visual's ``<origin xyz rpy>`` (URDF fixed-axis
roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll)). Mesh paths are relative to the URDF's folder.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.resources import asset_path

DEFAULT_RGBA = (0.8, 0.8, 0.8, 1.0)


@dataclass(frozen=True, eq=False)
class LinkVisual:
    link: str
    mesh_path: Path
    T_link_visual: np.ndarray  # (4, 4)
    rgba: tuple[float, float, float, float]
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


def _vector(text: str | None, what: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in (text or "0 0 0").split()])
    except ValueError:
        raise InvalidInput(f"{what}: {text!r} is not 3 numbers") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidInput(f"{what}: expected 3 finite numbers, got {text!r}")
    return v


def _origin(el: ET.Element | None, what: str) -> np.ndarray:
    T = np.eye(4)
    if el is not None:
        T[:3, :3] = Rotation.from_euler("xyz", _vector(el.get("rpy"), what + " rpy")).as_matrix()
        T[:3, 3] = _vector(el.get("xyz"), what + " xyz")
    return T


def _rgba(material: ET.Element | None, named: dict[str, tuple[float, ...]]) -> tuple[float, ...]:
    if material is None:
        return DEFAULT_RGBA
    color = material.find("color")
    if color is not None and color.get("rgba"):
        return tuple(float(c) for c in color.get("rgba").split())
    return named.get(material.get("name", ""), DEFAULT_RGBA)


def parse_link_visuals(urdf_path: str | Path) -> tuple[LinkVisual, ...]:
    """Every mesh ``<visual>`` of every link, in file order (other geometry types are skipped)."""
    path = Path(urdf_path)
    try:
        robot = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InvalidInput(f"cannot read URDF {path}: {exc}") from exc
    named = {m.get("name", ""): _rgba(m, {}) for m in robot.findall("material")}
    out = []
    for link in robot.iter("link"):
        name = link.get("name", "?")
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None or not mesh.get("filename"):
                continue
            filename = mesh.get("filename").removeprefix("file://")
            scale = tuple(_vector(mesh.get("scale", "1 1 1"), f"{path}: link {name} mesh scale"))
            out.append(
                LinkVisual(
                    name,
                    (path.parent / filename).resolve(),
                    _origin(visual.find("origin"), f"{path}: link {name} visual origin"),
                    _rgba(visual.find("material"), named),
                    scale,
                )
            )
    return tuple(out)


@cache
def default_visuals() -> tuple[LinkVisual, ...]:
    """The shipped model's visuals (models/yumi/yumi.urdf)."""
    return parse_link_visuals(asset_path("models", "yumi", "yumi.urdf"))


@cache
def load_visual_mesh(mesh_path: Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """The visual's mesh (loaded once per process; do not modify the returned object)."""
    try:
        mesh = trimesh.load(mesh_path, force="mesh")
    except (OSError, ValueError) as exc:
        raise InvalidInput(f"cannot load robot mesh {mesh_path}: {exc}") from exc
    if scale != (1.0, 1.0, 1.0):
        mesh = mesh.copy().apply_scale(scale)
    return mesh
