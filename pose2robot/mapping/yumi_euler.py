"""Paper 000's direct mapping for the YuMi: the twin's joint rotations split into Euler angles, angle for angle.

A second mapping mode beside the twin + Bezier mapping (``mapping/retarget.py``), as a
:data:`~pose2robot.sequences.temporal.FrameMapping`; it needs no inverse kinematics and no refinement.
Per arm, from the human twin corrected to the skeleton (``twins/human/correction.py``):

* **shoulder 3 -> 3** (paper 000 Eq. 3–4): the upper arm's rotation in the chest frame,
  ``G = G_chest^T G_upper_arm`` (identity at the twin's rest: arm down along -z, elbow bending toward +x),
  split into the robot's own shoulder axes 1, 2, 7, angle for angle. The rule needs three orthogonal axes
  at the robot's reference pose; YuMi's zero pose has axes 1 and 7 collinear (a singularity), so the
  reference pose is joint 2 at -90 deg (axes 1, 2, 7 orthonormal there, measured on the model). With the
  reference-pose axes ``P = [w1, w2, w7]`` (product of exponentials about the reference pose) the robot's
  upper-arm rotation ``R = exp(w1 q1) exp(w2 dq2) exp(w7 q7)`` is ``P Rx(q1) Ry(dq2) Rz(q7) P^T``, so
  ``(q1, dq2, q7) = XYZ Euler angles of P^T R P`` (``mapping/euler.py``; of the two solutions the one that
  needs the least clipping). ``R = G C``: the fixed calibration ``C`` takes the robot's reference upper-arm
  axis and elbow-bend direction to the twin's rest ones (-z and +x) — paper 000's robot has ``C = I``
  because its zero pose is the human rest pose; the YuMi's is not.
* **elbow 2 -> 1** (Eq. 7): ``Ω = π − arccos(cos φ cos θ)`` of the forearm's rotation in the upper arm
  (x along the forearm; ``euler.elbow_omega``), bend ``β = π − Ω``, and ``q3 = β − π/2`` (YuMi's arm is
  bent 90 deg at q3 = 0 and straight near q3 = −90 deg; measured on the model). Ω carries no sign; the
  twin may read a nearly straight elbow as hyperextended (forearm toward −x, up to 10 deg), and then
  ``β`` is taken negative (YuMi's elbow bends that way below q3 = −90 deg).
* wrists 4, 5, 6 stay at ``wrist_rad`` (a 15-joint skeleton has no hand orientation).

Every angle is clipped to ABB's limits; the frames where a joint was clipped are what the comparison in
docs/motion.md counts as limit hits. The mapping is stateless: the seed is ignored (the Euler split has no
branch to stay on, apart from the two Tait–Bryan solutions, chosen by the clipping they need).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from pose2robot.mapping.euler import elbow_omega, euler_solutions
from pose2robot.mapping.ik import arm_geometry, pointing_axes, rot
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import ARM_JOINTS, SIDES, HumanJoint
from pose2robot.twins.human.skeleton import mirror_skeleton
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, URDF_JOINT_NAMES, arm_slice

#: Joint 2 at the reference pose (rad): axes 1, 2, 7 are orthonormal there.
Q2_REF_RAD = -math.pi / 2
_DOWN = np.array([0.0, 0.0, -1.0])  # the twin's upper-arm axis in its own segment frame
_BEND = np.array([1.0, 0.0, 0.0])  # the twin's elbow-bend direction in the upper-arm frame


def _frame(axis: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """Orthonormal frame (columns) with the first column along ``axis`` and the second toward ``toward``."""
    a = axis / np.linalg.norm(axis)
    b = toward - a * (a @ toward)
    b /= np.linalg.norm(b)
    return np.stack([a, b, np.cross(a, b)], axis=1)


@dataclass(frozen=True, eq=False)
class _ArmCalibration:
    P: np.ndarray  # (3, 3) columns w1, w2, ±w7 at the reference pose (a proper rotation)
    sign7: float  # +1, or -1 where w7 had to be flipped to make P proper
    C: np.ndarray  # (3, 3) robot reference arm -> twin rest arm


@cache
def _calibration(side: str) -> _ArmCalibration:
    g = arm_geometry(side)
    r1 = g.R_o[0]
    w1 = r1 @ g.axes[0]
    r2 = r1 @ g.R_o[1]
    w2 = r2 @ g.axes[1]
    r7 = r2 @ rot(g.axes[1], Q2_REF_RAD) @ g.R_o[2]
    w7 = r7 @ g.axes[2]
    P = np.stack([w1, w2, w7], axis=1)
    sign7 = 1.0 if np.linalg.det(P) > 0 else -1.0
    P[:, 2] *= sign7
    if not np.allclose(P.T @ P, np.eye(3), atol=1e-3):
        raise AssertionError(f"YuMi {side} shoulder axes are not orthonormal at the reference pose")
    u, f, _, _ = pointing_axes(g, np.array([0.0, Q2_REF_RAD, 0.0, 0.0]))  # q3 = 0: bent 90 deg
    C = _frame(_DOWN, _BEND) @ _frame(u, f).T
    return _ArmCalibration(P, sign7, C)


def _clip_cost(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    return float(np.sum(np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)))


def euler_arm(side: str, R_upper_chest: np.ndarray, R_fore_upper: np.ndarray) -> np.ndarray:
    """(4,) unclipped (q1, q2, q7, q3) for an arm: the upper arm's rotation in the chest frame and the
    forearm's in the upper arm (twin segment frames)."""
    cal = _calibration(side)
    sl = arm_slice(side)
    lo, hi = LOWER_RAD[sl][[0, 1, 2]], UPPER_RAD[sl][[0, 1, 2]]
    R = R_upper_chest @ cal.C
    options = []
    for a, b, c in euler_solutions(cal.P.T @ R @ cal.P, "XYZ"):
        options.append(np.array([a, Q2_REF_RAD + b, cal.sign7 * c]))
    options = [(q + np.pi) % (2 * np.pi) - np.pi for q in options]
    shoulder = min(options, key=lambda q: _clip_cost(q, lo, hi))
    bend = math.pi - elbow_omega(R_fore_upper, _DOWN)
    if float((R_fore_upper @ _DOWN) @ _BEND) < 0.0:  # the twin reads a slight hyperextension (<= 10 deg)
        bend = -bend
    return np.array([*shoulder, bend - math.pi / 2])


def map_euler(p: np.ndarray, config: MappingConfig | None = None) -> tuple[np.ndarray, tuple[str, ...]]:
    """(q (14,) rad within ABB's limits, names of the clipped joints) for a skeleton (15, 3)."""
    config = config or MappingConfig()
    p = np.asarray(p, dtype=float)
    twin = correct_twin(mirror_skeleton(p) if config.mirror else p)
    g = twin.g
    chest = g[HumanJoint.NECK]
    q = np.zeros(14)
    for side in SIDES:
        _, elbow, wrist = ARM_JOINTS[side]
        sl = arm_slice(side)
        q[sl] = np.concatenate([euler_arm(side, chest.T @ g[elbow], g[elbow].T @ g[wrist]), config.wrist_rad])
    clipped = np.clip(q, LOWER_RAD, UPPER_RAD)
    names = tuple(n for n, a, b in zip(URDF_JOINT_NAMES, q, clipped, strict=True) if a != b)
    return clipped, names


def euler_mapping(config: MappingConfig | None = None) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray]:
    """Paper 000's direct mapping as a :data:`FrameMapping` (the seed is not needed)."""
    config = config or MappingConfig()

    def mapping(p: np.ndarray, _q_seed: np.ndarray | None) -> np.ndarray:
        return map_euler(p, config)[0]

    return mapping
