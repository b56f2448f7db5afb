"""The human digital twin: a 15-joint kinematic tree with its own segment lengths.

Rotation convention (docs/conventions.md): the twin stores one rotation per joint. ``R_local[j]`` of a
non-root joint ``j`` orients the segment that *ends* at ``j`` (``PARENT[j] -> j``) relative to the frame
of its parent segment; ``R_local[pelvis]`` is the orientation of the pelvis (root) frame in the outer
frame. Global segment frames compose down the tree, positions follow the rest offsets::

    G[root] = R_local[root],     G[j] = G[PARENT[j]] @ R_local[j]
    p[root] = p_root,            p[j] = p[PARENT[j]] + G[j] @ o[j],   o[j] = rest[j] - rest[PARENT[j]]

At rest every ``R_local`` is the identity and every segment frame equals the body frame (x forward,
y left, z up), so "the upper arm swings towards +x" means flexion, for either arm.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.twins.human.anthropometry import Anthropometry
from pose2robot.twins.human.joints import ARM_JOINTS, JOINT_NAMES, MIRROR_INDEX, PARENT_INDEX
from pose2robot.twins.human.limits import rom_violations

N_JOINTS = len(JOINT_NAMES)


@dataclass(frozen=True)
class HumanTwin:
    """Rest geometry of the twin (segment offsets from anthropometric ratios, scaled by stature)."""

    anthropometry: Anthropometry = field(default_factory=Anthropometry)

    def __post_init__(self) -> None:
        rest = self.anthropometry.rest_positions()
        offsets = np.zeros_like(rest)
        for j, parent in enumerate(PARENT_INDEX):
            if parent >= 0:
                offsets[j] = rest[j] - rest[parent]
        for arr in (rest, offsets):
            arr.setflags(write=False)
        object.__setattr__(self, "rest_positions_m", rest)
        object.__setattr__(self, "offsets_m", offsets)

    rest_positions_m: np.ndarray = field(init=False, repr=False)
    offsets_m: np.ndarray = field(init=False, repr=False)

    @classmethod
    def default(cls) -> HumanTwin:
        return _default_twin()

    @property
    def segment_lengths_m(self) -> np.ndarray:
        """(15,) length of the segment ending at each joint (0 for the root)."""
        lengths: np.ndarray = np.linalg.norm(self.offsets_m, axis=1)
        return lengths

    def forward_kinematics(
        self, r_local: np.ndarray, p_root_m: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (15, 3) and global segment frames (15, 3, 3) for local rotations (15, 3, 3)."""
        g = np.empty((N_JOINTS, 3, 3))
        p = np.empty((N_JOINTS, 3))
        g[0] = r_local[0]
        p[0] = np.zeros(3) if p_root_m is None else p_root_m
        for j in range(1, N_JOINTS):
            parent = PARENT_INDEX[j]
            g[j] = g[parent] @ r_local[j]
            p[j] = p[parent] + g[j] @ self.offsets_m[j]
        return p, g

    def rest_pose(self) -> TwinPose:
        return TwinPose(self, np.broadcast_to(np.eye(3), (N_JOINTS, 3, 3)).copy(), np.zeros(3))


@cache
def _default_twin() -> HumanTwin:
    return HumanTwin()


@dataclass(frozen=True)
class TwinPose:
    """A posed twin: local rotations (15, 3, 3) and the root position (3,), with FK results cached.

    ``hand_local``: optional hand orientation per side (side -> (3, 3)), relative to that side's forearm
    segment frame (``g[wrist]``) like every other joint rotation; the global hand frame (columns: hand
    direction, y, palm normal; ``twins/human/hands.py``) is :attr:`hand_frames`. Empty without hands."""

    twin: HumanTwin
    r_local: np.ndarray
    p_root_m: np.ndarray
    hand_local: Mapping[str, np.ndarray] = field(default_factory=dict)
    p_m: np.ndarray = field(init=False, repr=False)
    g: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p, g = self.twin.forward_kinematics(self.r_local, self.p_root_m)
        object.__setattr__(self, "p_m", p)
        object.__setattr__(self, "g", g)

    @property
    def hand_frames(self) -> dict[str, np.ndarray]:
        """Side -> (3, 3) global hand frame (same outer frame as ``g``): ``g[wrist] @ hand_local[side]``."""
        return {side: self.g[ARM_JOINTS[side][2]] @ r for side, r in self.hand_local.items()}

    def quaternions_wxyz(self) -> np.ndarray:
        """(15, 4) unit quaternions [w, x, y, z] of the local rotations, w >= 0."""
        return _wxyz(self.r_local)

    def positions_in_body_frame(self) -> np.ndarray:
        """(15, 3) joint positions in the twin's own pelvis frame (origin pelvis)."""
        p_body: np.ndarray = (self.p_m - self.p_m[0]) @ self.g[0]
        return p_body

    def to_json(self) -> dict[str, Any]:
        """Quaternions and positions per joint, plus the range-of-motion check of the pose (an estimated
        skeleton can be anatomically implausible; the twin still follows it, and says so here)."""
        q = self.quaternions_wxyz()
        violations = rom_violations(self.r_local)
        return {
            "joints": {name: [float(v) for v in q[i]] for i, name in enumerate(JOINT_NAMES)},
            "positions": {name: [float(v) for v in self.p_m[i]] for i, name in enumerate(JOINT_NAMES)},
            "quaternion_order": "wxyz",
            "units": "m",
            "range_of_motion_ok": not violations,
            "range_of_motion_violations": violations,
            **({"hands": self._hands_json()} if self.hand_local else {}),
        }

    def _hands_json(self) -> dict[str, Any]:
        frames = self.hand_frames
        return {
            side: {
                "quaternion_local": [float(v) for v in _wxyz(np.asarray(self.hand_local[side])[None])[0]],
                "direction": [float(v) for v in frames[side][:, 0]],
                "palm_normal": [float(v) for v in frames[side][:, 2]],
            }
            for side in self.hand_local
        }


def _wxyz(r: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions [w, x, y, z], w >= 0, of rotation matrices (n, 3, 3)."""
    xyzw = Rotation.from_matrix(r).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    out: np.ndarray = wxyz * np.where(wxyz[:, :1] < 0, -1.0, 1.0)
    return out


#: Reflection through the twin's sagittal plane (body frame y -> -y) and through the outer frame's x.
_M_BODY = np.diag([1.0, -1.0, 1.0])
_M_OUTER = np.diag([-1.0, 1.0, 1.0])


def mirror_twin(pose: TwinPose) -> TwinPose:
    """The mirror image of a twin pose, left and right swapped (what ``mirror_skeleton`` does to a skeleton).

    With reflections ``M_b`` (body frame, y -> -y) and ``M_o`` (outer frame, x -> -x, as
    ``mirror_skeleton``): local rotations ``R'[mirror(j)] = M_b R[j] M_b`` for every non-root joint, the
    root ``R'[root] = M_o R[root] M_b`` and ``p'_root = M_o p_root``; hand rotations like the non-root
    joints (the mirrored hand frame is ``M_o H M_b``, ``hands.py``). Needs a left/right symmetric twin.
    """
    r = pose.r_local[MIRROR_INDEX]
    r_new = _M_BODY @ r @ _M_BODY
    r_new[0] = _M_OUTER @ pose.r_local[0] @ _M_BODY
    other = {"left": "right", "right": "left"}
    hands = {other[side]: _M_BODY @ h @ _M_BODY for side, h in pose.hand_local.items()}
    return TwinPose(pose.twin, r_new, _M_OUTER @ pose.p_root_m, hands)
