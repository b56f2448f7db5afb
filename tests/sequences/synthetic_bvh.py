"""Hand-made BVH text for tests: a Bandai-Namco-named rig, Y-up, centimetres, facing +Z (left = +X).

Offsets are in a world-aligned rest frame (not bone-local as in the real Bandai files) so positions can be
written down by hand: standing with arms hanging, ``HIPS_Y`` cm pelvis height.
"""

from __future__ import annotations

import numpy as np

HIPS_Y = 90.0
# name, parent, offset (cm, Y up, person faces +Z, person's left is +X)
BANDAI_NODES: list[tuple[str, str | None, tuple[float, float, float]]] = [
    ("Hips", None, (0, HIPS_Y, 0)),
    ("Spine", "Hips", (0, 10, 0)),
    ("Chest", "Spine", (0, 20, 0)),
    ("Neck", "Chest", (0, 16, 0)),
    ("Head", "Neck", (0, 8, 0)),
    ("Shoulder_L", "Chest", (4, 12, 0)),
    ("UpperArm_L", "Shoulder_L", (14, 0, 0)),
    ("LowerArm_L", "UpperArm_L", (0, -28, 0)),
    ("Hand_L", "LowerArm_L", (0, -25, 0)),
    ("Shoulder_R", "Chest", (-4, 12, 0)),
    ("UpperArm_R", "Shoulder_R", (-14, 0, 0)),
    ("LowerArm_R", "UpperArm_R", (0, -28, 0)),
    ("Hand_R", "LowerArm_R", (0, -25, 0)),
    ("UpperLeg_L", "Hips", (9, -3, 0)),
    ("LowerLeg_L", "UpperLeg_L", (0, -40, 0)),
    ("Foot_L", "LowerLeg_L", (0, -40, 0)),
    ("Toes_L", "Foot_L", (0, -5, 12)),
    ("UpperLeg_R", "Hips", (-9, -3, 0)),
    ("LowerLeg_R", "UpperLeg_R", (0, -40, 0)),
    ("Foot_R", "LowerLeg_R", (0, -40, 0)),
    ("Toes_R", "Foot_R", (0, -5, 12)),
]
ROT = "Zrotation Xrotation Yrotation"


def bvh_text(
    nodes=BANDAI_NODES,
    frames: np.ndarray | None = None,
    frame_time: float = 1 / 30,
    head_end_offset: tuple[float, float, float] = (0, 0, 0),
    scale: float = 1.0,
) -> str:
    """BVH text of ``nodes`` (root with 6 channels, others 3); ``frames`` (F, 6 + 3 (N-1)) or 1 rest frame.

    ``scale`` multiplies every length (e.g. 0.01 for a file in metres)."""
    children: dict[str | None, list[int]] = {}
    for i, (_, parent, _) in enumerate(nodes):
        children.setdefault(parent, []).append(i)
    out = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        name, parent, off = nodes[i]
        pad = "  " * depth
        out.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        out.append(pad + "{")
        out.append(f"{pad}  OFFSET {' '.join(str(scale * v) for v in off)}")
        chans = f"6 Xposition Yposition Zposition {ROT}" if parent is None else f"3 {ROT}"
        out.append(f"{pad}  CHANNELS {chans}")
        kids = children.get(name, [])
        for k in kids:
            emit(k, depth + 1)
        if not kids:
            end = head_end_offset if name == "Head" else (0, 0, 0)
            out.extend(
                [
                    f"{pad}  End Site",
                    pad + "  {",
                    f"{pad}    OFFSET {' '.join(str(scale * v) for v in end)}",
                    pad + "  }",
                ]
            )
        out.append(pad + "}")

    emit(children[None][0], 0)
    n_ch = 6 + 3 * (len(nodes) - 1)
    if frames is None:
        frames = np.zeros((1, n_ch))
        frames[0, :3] = np.array(nodes[0][2]) * scale
    out += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time}"]
    out += [" ".join(f"{v:.6f}" for v in row) for row in frames]
    return "\n".join(out) + "\n"


def column(nodes, name: str, channel: str) -> int:
    """Motion column of ``channel`` ('Z'/'X'/'Y' rotation) of node ``name`` (root: 3 + ...)."""
    names = [n for n, _, _ in nodes]
    i = names.index(name)
    base = 0 if i == 0 else 6 + 3 * (i - 1)
    return base + (3 if i == 0 else 0) + "ZXY".index(channel)
