"""The human twin's own part meshes (``models/human_twin/meshes``) posed on a re-proportioned skeleton.

``pose2robot.twins.human.meshes`` stores each part in the rest frame of its carrier segment, relative to
the anchor joint (``PARENT[carrier]``), for a 1.75 m twin. Here each part is placed with the segment
frames ``G`` of :func:`~pose2robot.twins.human.correction.correct_twin` (exact segment directions, hinge
twist for elbows and knees) and stretched so it spans the skeleton's own segment:

    v_world = p[anchor] + G[carrier] · S · v_rest,   S = t (I - a aᵀ) + k a aᵀ

with ``a`` the carrier's rest direction, ``k = |p[carrier] - p[anchor]| / |rest offset|`` (segment length
ratio) and ``t`` the radial scale (stature / 1.75 x thickness x per-part jitter; hands and feet: no
thickness). Since ``G[carrier] a`` is the skeleton's segment direction, every part ends on its joints.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from pose2robot.twins.human.anthropometry import DEFAULT_STATURE_M
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.meshes import load_part_meshes, part_specs
from pose2robot.twins.human.model import HumanTwin


@cache
def _parts() -> tuple[tuple[str, J, J, np.ndarray, np.ndarray], ...]:
    meshes = load_part_meshes()
    return tuple(
        (
            s.name,
            s.carrier,
            s.anchor,
            np.asarray(meshes[s.name].vertices, dtype=float),
            np.asarray(meshes[s.name].faces),
        )
        for s in part_specs()
    )


def twin_part_joints() -> dict[str, tuple[J, ...]]:
    """Skeleton joints each twin part touches (hands and feet: only their wrist / ankle)."""
    out: dict[str, tuple[J, ...]] = {}
    for name, carrier, anchor, _, _ in _parts():
        out[name] = (carrier,) if name.endswith(("hand", "foot")) else (anchor, carrier)
    return out


def twin_body(
    p: np.ndarray, stature_m: float, thickness: float = 1.0, part_scale: dict[str, float] | None = None
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Meshes ``(part name, vertices (V, 3), faces (T, 3))`` of the twin posed at joints ``p`` (15, 3) m."""
    twin = HumanTwin.default()
    g = correct_twin(p, twin).g
    scale = part_scale or {}
    out = []
    for name, carrier, anchor, verts, faces in _parts():
        rest = twin.offsets_m[carrier]
        a = rest / np.linalg.norm(rest)
        k = np.linalg.norm(p[carrier] - p[anchor]) / np.linalg.norm(rest)
        t = stature_m / DEFAULT_STATURE_M * scale.get(name, 1.0)
        if not name.endswith(("hand", "foot")):
            t *= thickness
        s = t * (np.eye(3) - np.outer(a, a)) + k * np.outer(a, a)
        out.append((name, p[anchor] + verts @ (g[carrier] @ s).T, faces))
    return out
