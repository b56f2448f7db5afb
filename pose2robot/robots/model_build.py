"""Write the project's NAO and InMoov URDFs and simple link meshes from the BSD-3 reference URDFs (build time).

The reference meshes are NonCommercial-licensed and are not used. The project URDF keeps every link, joint
origin, axis, mimic and inertial of the reference byte-for-value; it drops the reference ``<visual>`` /
``<collision>`` elements and the ``<gazebo>`` / ``<transmission>`` blocks, and gives each link that has a
length (a child joint more than ``MIN_BONE_M`` away) a project mesh: capsules from the link origin to its
child joint origins. InMoov's limits are rewritten sorted (lower <= upper) and its velocity limits, all 0
in the source, are replaced by the stated assumption of ``INMOOV_VELOCITY_RAD_S`` (models/inmoov/README.md).

Nothing here runs in the product: the twins read the written URDFs.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import cast

import numpy as np
import trimesh

from pose2robot.errors import InvalidInput

MIN_BONE_M = 0.012
_SECTIONS = 10
#: Capsule radius (m) per robot, and a thinner one for finger/hand links.
RADIUS_M = {"nao": 0.022, "inmoov": 0.035}
FINGER_RADIUS_M = {"nao": 0.006, "inmoov": 0.009}
_FINGER_WORDS = ("finger", "thumb", "index", "middle", "ring", "pinky")
#: Extra solid shapes: link -> (kind, size m, centre m in the link frame).
BODY_SHAPES: dict[str, dict[str, tuple[str, tuple[float, ...], tuple[float, float, float]]]] = {
    "nao": {
        "torso": ("box", (0.09, 0.15, 0.17), (-0.01, 0.0, 0.04)),
        "Head": ("sphere", (0.06,), (0.0, 0.0, 0.06)),
        "l_ankle": ("box", (0.16, 0.08, 0.02), (0.02, 0.0, -0.036)),
        "r_ankle": ("box", (0.16, 0.08, 0.02), (0.02, 0.0, -0.036)),
    },
    "inmoov": {
        "pedestal_link": ("box", (0.30, 0.30, 1.10), (0.0, 0.0, 0.55)),
        "torso_link": ("box", (0.20, 0.30, 0.36), (0.0, 0.0, 0.20)),
        "head_link": ("sphere", (0.11,), (0.02, 0.0, 0.09)),
        "l_hand_link": ("box", (0.03, 0.08, 0.10), (0.0, 0.0, -0.05)),
        "r_hand_link": ("box", (0.03, 0.08, 0.10), (0.0, 0.0, -0.05)),
    },
}

#: Assumed InMoov velocity limits (rad/s) by joint-name prefix; see models/inmoov/README.md.
INMOOV_VELOCITY_RAD_S = {
    "waist": 1.0,
    "shoulder": 1.0,
    "upper_arm": 1.0,
    "elbow": 1.0,
    "wrist": 3.0,
    "head": 3.0,
    "jaw": 3.0,
    "eyes": 3.0,
    "l_eye": 3.0,
    "finger": 3.0,
}
_INMOOV_FINGERS = ("thumb", "index", "middle", "ring", "pinky")


def _xyz(el: ET.Element | None) -> np.ndarray:
    origin = el.find("origin") if el is not None else None
    if origin is None:
        return np.zeros(3)
    return np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])


def inmoov_velocity(joint: str) -> float:
    """The assumed velocity limit of an InMoov joint (rad/s)."""
    base = joint.removeprefix("l_").removeprefix("r_")
    if any(base.startswith(f) for f in _INMOOV_FINGERS):
        return INMOOV_VELOCITY_RAD_S["finger"]
    for prefix, v in INMOOV_VELOCITY_RAD_S.items():
        if base.startswith(prefix) or joint.startswith(prefix):
            return v
    raise InvalidInput(f"no InMoov velocity assumption for joint {joint!r}")


def link_shapes(robot_el: ET.Element, robot: str) -> dict[str, trimesh.Trimesh]:
    """One mesh per link that has a shape: capsules to child joints plus the robot's body shapes."""
    children: dict[str, list[np.ndarray]] = {}
    for j in robot_el.findall("joint"):
        parent_el = j.find("parent")
        parent = parent_el.get("link", "") if parent_el is not None else ""
        children.setdefault(parent, []).append(_xyz(j))
    out: dict[str, trimesh.Trimesh] = {}
    for link_el in robot_el.findall("link"):
        link = link_el.get("name", "")
        finger = any(w in link.lower() for w in _FINGER_WORDS)
        radius = FINGER_RADIUS_M[robot] if finger else RADIUS_M[robot]
        parts = [_capsule(np.zeros(3), p, radius) for p in children.get(link, []) if np.linalg.norm(p) > MIN_BONE_M]
        if link in BODY_SHAPES[robot]:
            kind, size, centre = BODY_SHAPES[robot][link]
            parts.append(_solid(kind, size, centre))
        if parts:
            out[link] = cast(trimesh.Trimesh, trimesh.util.concatenate(parts))  # Trimesh parts: a Trimesh
    return out


def _capsule(p0: np.ndarray, p1: np.ndarray, radius: float) -> trimesh.Trimesh:
    d = p1 - p0
    length = float(np.linalg.norm(d))
    T = trimesh.geometry.align_vectors([0, 0, 1], d / length)
    T[:3, 3] = (p0 + p1) / 2
    return trimesh.creation.capsule(height=length, radius=radius, count=[_SECTIONS, _SECTIONS], transform=T)


def _solid(kind: str, size: tuple[float, ...], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    if kind == "box":
        return trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(centre))
    return trimesh.creation.icosphere(subdivisions=2, radius=size[0]).apply_translation(centre)


def project_urdf(reference_urdf: Path, robot: str) -> tuple[ET.ElementTree, dict[str, trimesh.Trimesh]]:
    """The project URDF tree and its link meshes (``meshes/<link>.stl`` references) for ``robot``."""
    if robot not in RADIUS_M:
        raise InvalidInput(f"robot must be one of {sorted(RADIUS_M)}, got {robot!r}")
    tree = ET.parse(reference_urdf)
    root = copy.deepcopy(tree.getroot())
    for tag in ("gazebo", "transmission"):
        for el in root.findall(tag):
            root.remove(el)
    for link_el in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link_el.findall(tag):
                link_el.remove(el)
    if robot == "inmoov":
        for j in root.findall("joint"):
            limit = j.find("limit")
            if limit is None or j.get("type") == "fixed":
                continue
            lo, hi = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
            limit.set("lower", repr(min(lo, hi)))
            limit.set("upper", repr(max(lo, hi)))
            limit.set("velocity", repr(inmoov_velocity(j.get("name", ""))))
    meshes = link_shapes(root, robot)
    material = ET.Element("material", name="project_grey")
    ET.SubElement(material, "color", rgba="0.75 0.77 0.80 1")
    root.insert(0, material)
    for link_el in root.findall("link"):
        name = link_el.get("name", "")
        if name in meshes:
            visual = ET.Element("visual")
            ET.SubElement(visual, "origin", xyz="0 0 0", rpy="0 0 0")
            geometry = ET.SubElement(visual, "geometry")
            ET.SubElement(geometry, "mesh", filename=f"meshes/{name}.stl")
            ET.SubElement(visual, "material", name="project_grey")
            link_el.insert(0, visual)
    out = ET.ElementTree(root)
    ET.indent(out, space="  ")
    return out, meshes


def build(reference_urdf: Path, robot: str, out_dir: Path) -> Path:
    """Write ``out_dir/<robot>.urdf`` and ``out_dir/meshes/<link>.stl``; return the URDF path."""
    tree, meshes = project_urdf(reference_urdf, robot)
    (out_dir / "meshes").mkdir(parents=True, exist_ok=True)
    for old in (out_dir / "meshes").glob("*.stl"):
        old.unlink()
    for link, mesh in sorted(meshes.items()):
        mesh.export(out_dir / "meshes" / f"{link}.stl")
    path = out_dir / f"{robot}.urdf"
    header = (
        f"<!-- Generated by scripts/build_robot_models.py from the BSD-3 reference {reference_urdf.name}: kinematics"
        " unchanged, project meshes; see README.md. Do not edit by hand. -->\n"
    )
    root = tree.getroot()
    assert root is not None
    path.write_text('<?xml version="1.0"?>\n' + header + ET.tostring(root, encoding="unicode") + "\n")
    return path
