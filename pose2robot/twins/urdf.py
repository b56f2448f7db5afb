"""One URDF reader for every robot twin and the viewer: joints (origin, axis, type, limits, mimic) and visuals.

The file is parsed once with ``xml.etree`` into frozen values; nothing here knows a particular robot.
Consumers (``twins/yumi/model.py``, ``twins/kinematics.py``, ``viewer/robot_visuals.py``) check what they
need (e.g. the YuMi twin accepts only revolute and fixed joints).

Frames follow the URDF specification: a joint's ``origin`` is ``T_parent_joint`` (4x4, parent link frame
-> joint frame at q = 0) built from ``<origin xyz rpy>`` with fixed-axis roll-pitch-yaw,
``R = Rz(yaw) Ry(pitch) Rx(roll)``; ``axis`` is a unit vector in the joint frame; the child link frame is
``T_parent_joint @ Rot(axis, q)`` (revolute/continuous). Lengths in metres, angles in radians, velocity
limits in rad/s. A visual's ``origin`` is ``T_link_visual``; mesh paths are resolved against the URDF's
folder (a ``file://`` prefix is dropped; ``package://`` paths are kept as written, unresolved).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput

DEFAULT_RGBA = (0.8, 0.8, 0.8, 1.0)


@dataclass(frozen=True)
class Mimic:
    """``q_this = multiplier * q_joint + offset`` (URDF ``<mimic>``)."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True, eq=False)
class UrdfJoint:
    """One ``<joint>`` as written (eq=False: identity comparison, arrays inside).

    ``lower``/``upper``/``velocity``/``effort`` are ``None`` when the file has no ``<limit>`` or the
    attribute is absent; they are stored as written (a file may store lower > upper).
    """

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) T_parent_joint
    axis: np.ndarray  # (3,) unit, joint frame
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None
    mimic: Mimic | None = None

    def __post_init__(self) -> None:
        self.origin.setflags(write=False)
        self.axis.setflags(write=False)


@dataclass(frozen=True, eq=False)
class UrdfVisual:
    """One mesh ``<visual>`` of a link: draw ``mesh_path`` (scaled) at ``T_base_link @ origin``."""

    link: str
    mesh_path: Path
    origin: np.ndarray  # (4, 4) T_link_visual
    rgba: tuple[float, float, float, float]
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True, eq=False)
class UrdfRobot:
    """A parsed URDF: robot name, links and joints in file order, mesh visuals in file order."""

    name: str
    path: Path
    links: tuple[str, ...]
    joints: tuple[UrdfJoint, ...]
    visuals: tuple[UrdfVisual, ...]

    def joint(self, name: str) -> UrdfJoint:
        for j in self.joints:
            if j.name == name:
                return j
        raise InvalidInput(f"{self.path}: no joint named {name!r}; joints are {[j.name for j in self.joints]}")

    @property
    def root(self) -> str:
        """The one link that is no joint's child."""
        children = {j.child for j in self.joints}
        roots = [link for link in self.links if link not in children]
        if len(roots) != 1:
            raise InvalidInput(f"{self.path}: a URDF tree needs exactly one root link, found {roots}")
        return roots[0]


def floats(text: str | None, default: tuple[float, ...], what: str) -> np.ndarray:
    """Parse a space-separated list of ``len(default)`` finite numbers (``default`` when absent)."""
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError as exc:
        raise InvalidInput(f"{what}: {text!r} is not a list of numbers") from exc
    if values.shape != (len(default),) or not np.isfinite(values).all():
        raise InvalidInput(f"{what}: expected {len(default)} finite numbers, got {text!r}")
    return values


def origin_matrix(xyz: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """4x4 transform of a URDF origin: translation ``xyz``, rotation Rz(yaw) Ry(pitch) Rx(roll)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def _origin(el: ET.Element | None, what: str) -> np.ndarray:
    if el is None:
        return np.eye(4)
    return origin_matrix(
        floats(el.get("xyz"), (0, 0, 0), what + " xyz"), floats(el.get("rpy"), (0, 0, 0), what + " rpy")
    )


def _number(el: ET.Element, attr: str, what: str) -> float | None:
    text = el.get(attr)
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        raise InvalidInput(f"{what}: {attr}={text!r} is not a number") from None
    if not np.isfinite(v):
        raise InvalidInput(f"{what}: {attr}={text!r} must be finite")
    return v


def _joint(el: ET.Element, path: Path) -> UrdfJoint:
    name = el.get("name", "?")
    what = f"{path}: joint {name}"
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise InvalidInput(f"{what} lacks <parent link=...> or <child link=...>")
    axis_el = el.find("axis")
    axis = floats(axis_el.get("xyz") if axis_el is not None else None, (1, 0, 0), what + " axis")
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        if el.get("type") != "fixed":  # a fixed joint's axis is unused; some files write 0 0 0
            raise InvalidInput(f"{what}: axis {axis} has zero length")
        axis, norm = np.array([1.0, 0.0, 0.0]), 1.0
    limit = el.find("limit")
    lim = {
        a: (_number(limit, a, what + " limit") if limit is not None else None)
        for a in ("lower", "upper", "velocity", "effort")
    }
    mimic_el = el.find("mimic")
    mimic = None
    if mimic_el is not None:
        if not mimic_el.get("joint"):
            raise InvalidInput(f"{what}: <mimic> needs a joint attribute")
        mult = _number(mimic_el, "multiplier", what + " mimic")
        off = _number(mimic_el, "offset", what + " mimic")
        mimic = Mimic(mimic_el.get("joint", ""), 1.0 if mult is None else mult, 0.0 if off is None else off)
    return UrdfJoint(
        name=name,
        type=el.get("type", ""),
        parent=parent.get("link", ""),
        child=child.get("link", ""),
        origin=_origin(el.find("origin"), f"{what} origin"),
        axis=axis / norm,
        mimic=mimic,
        **lim,
    )


def _rgba(
    material: ET.Element | None, named: dict[str, tuple[float, float, float, float]]
) -> tuple[float, float, float, float]:
    if material is None:
        return DEFAULT_RGBA
    color = material.find("color")
    if color is not None and color.get("rgba"):
        r, g, b, a = floats(color.get("rgba"), (0, 0, 0, 0), f"material {material.get('name', '?')} rgba")
        return (float(r), float(g), float(b), float(a))
    return named.get(material.get("name", ""), DEFAULT_RGBA)


def _visuals(robot: ET.Element, path: Path) -> tuple[UrdfVisual, ...]:
    named = {m.get("name", ""): _rgba(m, {}) for m in robot.findall("material")}
    out = []
    for link in robot.findall("link"):
        name = link.get("name", "?")
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            filename = mesh.get("filename") if mesh is not None else None
            if mesh is None or not filename:
                continue
            filename = filename.removeprefix("file://")
            mesh_path = Path(filename) if filename.startswith("package://") else (path.parent / filename).resolve()
            sx, sy, sz = floats(mesh.get("scale", "1 1 1"), (1, 1, 1), f"{path}: link {name} mesh scale")
            out.append(
                UrdfVisual(
                    name,
                    mesh_path,
                    _origin(visual.find("origin"), f"{path}: link {name} visual origin"),
                    _rgba(visual.find("material"), named),
                    (float(sx), float(sy), float(sz)),
                )
            )
    return tuple(out)


def parse_urdf(urdf_path: str | Path, what: str = "URDF") -> UrdfRobot:
    """Read a URDF file; ``what`` names it in errors (e.g. ``"YuMi URDF"``)."""
    path = Path(urdf_path)
    try:
        robot = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InvalidInput(f"cannot read {what} {path}: {exc}") from exc
    if robot.tag != "robot":
        raise InvalidInput(f"cannot read {what} {path}: the root element is <{robot.tag}>, expected <robot>")
    links = tuple(link.get("name", "?") for link in robot.findall("link"))
    joints = tuple(_joint(el, path) for el in robot.findall("joint"))  # not <transmission>'s
    return UrdfRobot(robot.get("name", ""), path, links, joints, _visuals(robot, path))
