"""Geometry of a posed body for the renderer: one closed low-poly mesh per body part.

Until the human twin's own segment meshes are used, each part is a capsule (or ellipsoid-capped capsule)
between two points with elliptical cross-section radii ``(r_a, r_b)``; radii scale with stature and a
thickness factor. Parts: the 14 segments of :data:`~pose2robot.twins.human.joints.SEGMENT_OF` plus
hands and feet (not joints of the skeleton, but they make wrists and ankles look like wrists and ankles).

``PART_JOINTS`` lists the skeleton joints each part touches: a joint counts as self-visible when the
rendered surface at its pixel belongs to one of its own parts.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from pose2robot.twins.human.frames import facing_axes
from pose2robot.twins.human.joints import HumanJoint as J

_SIDES = (("left", "LEFT"), ("right", "RIGHT"))


@dataclass(frozen=True)
class PartSpec:
    """A capsule from joint ``start`` to joint ``end`` (or a point ``extend`` x segment length beyond it);
    radii in metres for a 1.75 m person: ``r_a`` across the body (left-right), ``r_b`` front-back."""

    name: str
    start: J
    end: J
    r_a: float
    r_b: float
    shrink: tuple[float, float] = (0.0, 0.0)  # fraction of the length removed at (start, end)
    end_on_surface: bool = False  # pull the end cap in so its surface (not its centre) touches ``end``


def _specs() -> tuple[PartSpec, ...]:
    specs = [
        PartSpec("spine", J.PELVIS, J.NECK, 0.15, 0.10, (0.0, 0.12)),
        PartSpec("neck", J.NECK, J.HEAD, 0.055, 0.055, (0.0, 0.55)),
        PartSpec("head", J.NECK, J.HEAD, 0.080, 0.095, (0.35, 0.0), end_on_surface=True),
    ]
    for side, up in _SIDES:

        def s(n: str, up: str = up) -> J:
            return J[f"{up}_{n}"]

        specs += [
            PartSpec(f"{side}_clavicle", J.NECK, s("SHOULDER"), 0.055, 0.055, (0.15, 0.0)),
            PartSpec(f"{side}_upper_arm", s("SHOULDER"), s("ELBOW"), 0.050, 0.050),
            PartSpec(f"{side}_forearm", s("ELBOW"), s("WRIST"), 0.040, 0.038),
            PartSpec(f"{side}_pelvis", J.PELVIS, s("HIP"), 0.090, 0.085),
            PartSpec(f"{side}_thigh", s("HIP"), s("KNEE"), 0.075, 0.075),
            PartSpec(f"{side}_shank", s("KNEE"), s("ANKLE"), 0.052, 0.055),
        ]
    return tuple(specs)


PART_SPECS: tuple[PartSpec, ...] = _specs()
PART_NAMES: tuple[str, ...] = (
    *(p.name for p in PART_SPECS),
    "left_hand",
    "left_foot",
    "right_hand",
    "right_foot",
)
PART_JOINTS: dict[str, tuple[J, ...]] = {
    **{p.name: (p.start, p.end) for p in PART_SPECS},
    "head": (J.HEAD,),
    "neck": (J.NECK,),
    "spine": (J.PELVIS, J.NECK),
    **{f"{side}_hand": (J[f"{up}_WRIST"],) for side, up in _SIDES},
    **{f"{side}_foot": (J[f"{up}_ANKLE"],) for side, up in _SIDES},
}


@cache
def unit_capsule(n_around: int = 10, n_cap_rings: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-sphere vertices (V, 3), faces (T, 3) outward-CCW, and (V,) +1/-1 cap flags of a capsule.

    A vertex ``(x, y, z)`` of the cap with flag ``s`` is placed at ``centre + r_a x a + r_b y b +
    (r_z z + s L / 2) axis``: the two hemispheres are pulled apart along the axis and the band between the
    two equator rings forms the cylinder.
    """
    lat_top = np.linspace(0, np.pi / 2, n_cap_rings + 1)[1:]  # polar angle of the top rings (last: equator)
    rings = [(t, 1.0) for t in lat_top] + [(np.pi - t, -1.0) for t in lat_top[::-1]]
    phi = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    verts, flags = [[0.0, 0.0, 1.0]], [1.0]
    for theta, s in rings:
        verts += [[np.sin(theta) * np.cos(p), np.sin(theta) * np.sin(p), np.cos(theta)] for p in phi]
        flags += [s] * n_around
    verts.append([0.0, 0.0, -1.0])
    flags.append(-1.0)
    faces = []
    first = lambda r: 1 + r * n_around  # noqa: E731
    for k in range(n_around):
        faces.append([0, first(0) + k, first(0) + (k + 1) % n_around])
    for r in range(len(rings) - 1):
        for k in range(n_around):
            a, b = first(r) + k, first(r) + (k + 1) % n_around
            c, d = first(r + 1) + k, first(r + 1) + (k + 1) % n_around
            faces += [[a, c, d], [a, d, b]]
    last, bottom = first(len(rings) - 1), len(verts) - 1
    for k in range(n_around):
        faces.append([bottom, last + (k + 1) % n_around, last + k])
    return np.array(verts), np.array(faces), np.array(flags)


def capsule(
    p0: np.ndarray, p1: np.ndarray, r_a: float, r_b: float, across: np.ndarray, r_cap: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """World vertices (V, 3) and faces of a capsule from ``p0`` to ``p1``; cross-section radius ``r_a`` along
    ``across`` (made orthogonal to the axis) and ``r_b`` along the third axis; caps of height ``r_cap``."""
    verts, faces, flags = unit_capsule()
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    axis = axis / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
    a = across - np.dot(across, axis) * axis
    if np.linalg.norm(a) < 1e-6:
        a = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    rz = min(r_a, r_b) if r_cap is None else r_cap
    centre = 0.5 * (p0 + p1)
    world = (
        centre
        + np.outer(verts[:, 0] * r_a, a)
        + np.outer(verts[:, 1] * r_b, b)
        + np.outer(verts[:, 2] * rz + flags * length / 2, axis)
    )
    return world, faces


def capsule_body(
    p: np.ndarray, stature_m: float, thickness: float = 1.0, part_scale: dict[str, float] | None = None
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Meshes ``(part name, vertices (V, 3), faces (T, 3))`` of a body posed at joints ``p`` (15, 3) m.

    Radii are the :data:`PART_SPECS` values x ``stature / 1.75 x thickness x part_scale[name]``.
    """
    k = stature_m / 1.75 * thickness
    scale = part_scale or {}
    fwd, left, _ = facing_axes(p)
    out = []
    for spec in PART_SPECS:
        p0, p1 = p[spec.start], p[spec.end]
        d = p1 - p0
        q0, q1 = p0 + spec.shrink[0] * d, p1 - spec.shrink[1] * d
        s = k * scale.get(spec.name, 1.0)
        if spec.end_on_surface:
            q1 = q1 - s * min(spec.r_a, spec.r_b) * d / max(np.linalg.norm(d), 1e-9)
        across = left if spec.name in ("spine", "neck", "head") or "pelvis" in spec.name else fwd
        r_a, r_b = (spec.r_a, spec.r_b) if across is left else (spec.r_b, spec.r_a)
        out.append((spec.name, *capsule(q0, q1, s * r_a, s * r_b, across)))
    for side, up in _SIDES:
        s = k * scale.get(f"{side}_hand", 1.0)
        wrist, elbow = p[J[f"{up}_WRIST"]], p[J[f"{up}_ELBOW"]]
        hand_dir = (wrist - elbow) / max(np.linalg.norm(wrist - elbow), 1e-9)
        out.append(
            (
                f"{side}_hand",
                *capsule(wrist + 0.02 * s * hand_dir, wrist + 0.12 * s * hand_dir, 0.040 * s, 0.018 * s, fwd),
            )
        )
        s = k * scale.get(f"{side}_foot", 1.0)
        ankle = p[J[f"{up}_ANKLE"]]
        knee = p[J[f"{up}_KNEE"]]
        shank = (ankle - knee) / max(np.linalg.norm(ankle - knee), 1e-9)
        toe_dir = fwd - np.dot(fwd, shank) * shank
        toe_dir /= max(np.linalg.norm(toe_dir), 1e-9)
        heel = ankle + 0.04 * s * shank - 0.03 * s * toe_dir
        out.append((f"{side}_foot", *capsule(heel, heel + 0.20 * s * toe_dir, 0.045 * s, 0.035 * s, left)))
    return out
