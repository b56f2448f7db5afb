"""The project's own simple YuMi link shapes (build time only; needs trimesh).

No CAD is used: every link is a capsule from its frame origin to the next joint origin plus a cylindrical
housing around the next joint axis, sized roughly like the real IRB 14000 arm segments (radii below,
metres). The body is a foot box plus a torso box, the flange a disc, the gripper a box with two finger
blocks. Shapes are expressed in the link's own URDF frame, so the URDF's visual origin is the identity.
Collision meshes are the convex hull of each part (one hull per primitive, concatenated).
"""

from __future__ import annotations

from typing import cast

import numpy as np
import numpy.typing as npt
import trimesh

from pose2robot.twins.yumi.urdf_build import ChainJoint

#: Capsule radius (m) of yumi_link_k, k = chain position 1..6 (ABB axes 1, 2, 7, 3, 4, 5).
LINK_RADIUS_M = (0.048, 0.045, 0.042, 0.040, 0.036, 0.032)
FLANGE_RADIUS_M = 0.020
#: Gripper base box (x, y, z) in gripper_<s>_base, from the flange plane to the finger mounts.
GRIPPER_BOX_M = (0.050, 0.095, 0.080)
FINGER_BOX_M = (0.018, 0.010, 0.030)
_SECTIONS = 16


def _rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _capsule(p0: np.ndarray, p1: np.ndarray, radius: float) -> trimesh.Trimesh:
    d = np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.linalg.norm(d))
    if length < 1e-6:
        sphere: trimesh.Trimesh = trimesh.creation.icosphere(subdivisions=2, radius=radius)
        sphere.apply_translation(p0)
        return sphere
    T = trimesh.geometry.align_vectors([0, 0, 1], d / length)
    T[:3, 3] = (np.asarray(p0) + np.asarray(p1)) / 2
    return trimesh.creation.capsule(height=length, radius=radius, count=[_SECTIONS, _SECTIONS], transform=T)


def _cylinder(center: np.ndarray, axis: np.ndarray, radius: float, length: float) -> trimesh.Trimesh:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    seg = np.stack([center - a * length / 2, center + a * length / 2])
    cylinder: trimesh.Trimesh = trimesh.creation.cylinder(radius=radius, segment=seg, sections=_SECTIONS)
    return cylinder


def _box(extents: npt.ArrayLike, center: npt.ArrayLike) -> trimesh.Trimesh:
    box: trimesh.Trimesh = trimesh.creation.box(
        extents=extents, transform=trimesh.transformations.translation_matrix(center)
    )
    return box


def arm_link_parts(next_joint: ChainJoint, radius: float) -> list[trimesh.Trimesh]:
    """Capsule to the next joint origin and a housing (length 2.2 r) around the next joint axis."""
    p_next = np.array(next_joint.xyz)
    axis_next = _rpy_matrix(next_joint.rpy) @ np.array(next_joint.axis)
    return [_capsule(np.zeros(3), p_next, radius), _cylinder(p_next, axis_next, radius, 2.2 * radius)]


def body_parts() -> list[trimesh.Trimesh]:
    """Foot (0.40 x 0.50 x 0.10 m) and torso box reaching the shoulder mounts (z ~ 0.41 m)."""
    return [_box((0.40, 0.50, 0.10), (-0.06, 0.0, 0.05)), _box((0.22, 0.20, 0.46), (-0.05, 0.0, 0.33))]


def flange_parts() -> list[trimesh.Trimesh]:
    """The 7 mm flange disc between yumi_link_7 and the gripper (link_7 frame, along +z)."""
    return [_cylinder(np.array([0, 0, 0.0035]), np.array([0, 0, 1.0]), FLANGE_RADIUS_M, 0.007)]


def gripper_parts() -> list[trimesh.Trimesh]:
    x, y, z = GRIPPER_BOX_M
    return [_box((x, y, z), (0.0, 0.0, z / 2))]


def finger_parts() -> list[trimesh.Trimesh]:
    x, y, z = FINGER_BOX_M
    return [_box((x, y, z), (0.0, 0.0, z / 2))]


def visual_mesh(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return cast(trimesh.Trimesh, trimesh.util.concatenate(parts))


def collision_mesh(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return cast(trimesh.Trimesh, trimesh.util.concatenate([p.convex_hull for p in parts]))


def link_parts(chain: list[ChainJoint]) -> dict[str, list[trimesh.Trimesh]]:
    """Shapes of every link of one side's chain (7 revolute joints, flange mount, finger mounts)."""
    parts: dict[str, list[trimesh.Trimesh]] = {}
    revolute = [cj for cj in chain if cj.type == "revolute"]
    for k, cj in enumerate(revolute[:-1]):
        parts[cj.child] = arm_link_parts(revolute[k + 1], LINK_RADIUS_M[k])
    parts[revolute[-1].child] = flange_parts()
    for cj in chain:
        if cj.child.endswith("_base"):
            parts[cj.child] = gripper_parts()
        elif "_finger_" in cj.child:
            parts[cj.child] = finger_parts()
    return parts
