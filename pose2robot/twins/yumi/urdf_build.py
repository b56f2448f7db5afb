"""Write the project's YuMi URDF from the reference joint table (build time only).

Input is ``yumi_chain.json`` (joint-by-joint origins, axes and limits taken from the BSD-2 Örebro URDF, see
models/yumi/README.md). Output is a plain URDF rooted at ``yumi_body`` whose

* 14 revolute joints carry the reference origins/axes and the position/velocity limits of
  :mod:`pose2robot.twins.yumi.joints` (ABB's product specification; the build refuses to run when the
  reference disagrees with them by more than ``LIMIT_TOL_RAD``);
* flange (``gripper_<s>_base``) and gripper fingers are fixed links (fingers held closed, q = 0);
* links reference the project's own meshes by relative path (``meshes/<link>.stl``).

Nothing here runs in the product: :mod:`pose2robot.twins.yumi.model` reads the written URDF.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import (
    CHAIN_ABB_AXES,
    LOWER_RAD,
    MAX_SPEED_RAD_S,
    UPPER_RAD,
    URDF_NAME_TO_JOINT,
)

#: Tolerance between the reference limits (JSON, 10 decimals) and joints.py.
LIMIT_TOL_RAD = 1e-9
#: Effort limit written for every arm joint: a placeholder (URDF requires one), not an ABB figure.
EFFORT_PLACEHOLDER_NM = 300.0
SIDE_LETTER = {"left": "l", "right": "r"}
_SNAP_TOL = 1e-9


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the reference table: URDF names, origin (xyz m, rpy rad) and axis (unit, child frame)."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float] | None = None


def _snap(v: float) -> float:
    """Replace a value within 1e-9 of a multiple of pi/2 by the exact one (the JSON rounds to 10 decimals)."""
    k = round(v / (math.pi / 2))
    exact = k * math.pi / 2
    return exact if abs(v - exact) < _SNAP_TOL else float(v)


def _vec3(values: Iterable[Any]) -> tuple[float, float, float]:
    """Three floats; raises ValueError for another count (read as a malformed entry)."""
    x, y, z = (float(v) for v in values)
    return x, y, z


def _chain_joint(d: dict[str, Any]) -> ChainJoint:
    try:
        return ChainJoint(
            name=d["name"],
            type=d["type"],
            parent=d["parent"],
            child=d["child"],
            xyz=_vec3(d["origin_xyz"]),
            rpy=_vec3(_snap(float(v)) for v in d["origin_rpy"]),
            axis=_vec3(d["axis"]) if "axis" in d else None,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInput(f"reference joint entry {d.get('name', d)!r} is malformed: {exc!r}") from exc


def read_reference_chain(chain_json: Path) -> dict[str, list[ChainJoint]]:
    """Read ``yumi_chain.json``: per side (``"left"``/``"right"``) the 7 revolute joints, the flange mount,
    then that side's finger mounts (turned into fixed joints). Limits are checked against joints.py."""
    data = json.loads(Path(chain_json).read_text())
    chains: dict[str, list[ChainJoint]] = {}
    for side, letter in SIDE_LETTER.items():
        entries = data[side]
        revolute = [e for e in entries if e["type"] == "revolute"]
        axes = tuple(e["abb_axis"] for e in revolute)
        if axes != CHAIN_ABB_AXES:
            raise InvalidInput(f"{side} arm: expected ABB axes {CHAIN_ABB_AXES} in chain order, got {axes}")
        for e in revolute:
            j = URDF_NAME_TO_JOINT[e["name"]]
            ours_by_key = {"lower": LOWER_RAD[j], "upper": UPPER_RAD[j], "velocity": MAX_SPEED_RAD_S[j]}
            for key, ours in ours_by_key.items():
                if abs(float(e[key]) - ours) > LIMIT_TOL_RAD:
                    raise InvalidInput(f"{e['name']}: reference {key} {e[key]} differs from joints.py {ours}")
        fingers = [
            {**g, "type": "fixed", "name": g["child"] + "_mount"}
            for g in data["gripper"]["joints"]
            if g["parent"] == f"gripper_{letter}_base"
        ]
        chains[side] = [_chain_joint(e) for e in entries + fingers]
    return chains


def _fmt(values: Iterable[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _mesh_geometry(parent: ET.Element, tag: str, mesh_file: str, material: str | None) -> None:
    el = ET.SubElement(parent, tag)
    ET.SubElement(el, "origin", xyz="0 0 0", rpy="0 0 0")
    geom = ET.SubElement(el, "geometry")
    ET.SubElement(geom, "mesh", filename=mesh_file)
    if material:
        ET.SubElement(el, "material", name=material)


def _link(robot: ET.Element, name: str, mesh_files: dict[str, tuple[str, str]], material: str) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if name in mesh_files:
        visual, collision = mesh_files[name]
        _mesh_geometry(link, "visual", visual, material)
        _mesh_geometry(link, "collision", collision, None)


def _joint(robot: ET.Element, cj: ChainJoint) -> None:
    joint = ET.SubElement(robot, "joint", name=cj.name, type=cj.type)
    ET.SubElement(joint, "parent", link=cj.parent)
    ET.SubElement(joint, "child", link=cj.child)
    ET.SubElement(joint, "origin", xyz=_fmt(cj.xyz), rpy=_fmt(cj.rpy))
    if cj.type == "revolute":
        if cj.axis is None:
            raise InvalidInput(f"revolute joint {cj.name} has no axis; give its unit axis (x, y, z)")
        j = URDF_NAME_TO_JOINT[cj.name]
        ET.SubElement(joint, "axis", xyz=_fmt(cj.axis))
        ET.SubElement(
            joint,
            "limit",
            lower=repr(float(LOWER_RAD[j])),
            upper=repr(float(UPPER_RAD[j])),
            velocity=repr(float(MAX_SPEED_RAD_S[j])),
            effort=repr(EFFORT_PLACEHOLDER_NM),
        )


def urdf_tree(chains: dict[str, list[ChainJoint]], mesh_files: dict[str, tuple[str, str]]) -> ET.ElementTree:
    """The URDF as an element tree; ``mesh_files`` maps link name -> (visual, collision) relative paths."""
    robot = ET.Element("robot", name="yumi")
    robot.append(
        ET.Comment(
            " Generated by scripts/build_yumi_model.py; do not edit. Kinematics: OrebroUniversity/yumi"
            " (BSD-2-Clause, see models/yumi/README.md). Position/velocity limits: ABB IRB 14000 specification"
            f" (pose2robot/twins/yumi/joints.py). effort={EFFORT_PLACEHOLDER_NM:g} is a placeholder, not an ABB"
            " figure. Meshes: simple shapes made by the project. "
        )
    )
    for name, rgba in (("yumi_light_grey", "0.85 0.85 0.85 1"), ("yumi_dark_grey", "0.3 0.3 0.32 1")):
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=rgba)
    _link(robot, "yumi_body", mesh_files, "yumi_light_grey")
    for side in SIDE_LETTER:
        for cj in chains[side]:
            _joint(robot, cj)
            material = "yumi_dark_grey" if cj.child.startswith("gripper") else "yumi_light_grey"
            _link(robot, cj.child, mesh_files, material)
    tree = ET.ElementTree(robot)
    ET.indent(tree, space="  ")
    return tree


def write_urdf(tree: ET.ElementTree, path: Path) -> None:
    """Write the tree as UTF-8 XML with declaration."""
    tree.write(path, encoding="utf-8", xml_declaration=True)
