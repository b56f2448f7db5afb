"""Test skeletons and independent reference helpers for the mapping tests (no pose2robot mapping code).

Skeletons are (15, 3) arrays in ``HumanJoint`` order. ``person_like`` poses the twin's FK with random
rotations and stretches every segment (another person's proportions); ``wild`` is a random joint cloud.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.mapping.ik import aim_arm, arm_geometry
from pose2robot.twins.human.joints import JOINT_NAMES, PARENT_INDEX, HumanJoint
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import read_skeleton_file
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, arm_slice

J = HumanJoint
DATA = Path(__file__).resolve().parents[1] / "data"
CMU_SKELETONS = DATA / "mocap_skeletons_cmu.jsonl"


def person_like(rng: np.random.Generator, spread: float = 0.6) -> np.ndarray:
    twin = HumanTwin.default()
    r = Rotation.from_rotvec(rng.normal(size=(15, 3)) * spread).as_matrix()
    p, _ = twin.forward_kinematics(r)
    out = np.zeros_like(p)
    stretch = rng.uniform(0.7, 1.4, size=15)
    for j in range(1, 15):
        out[j] = out[PARENT_INDEX[j]] + stretch[j] * (p[j] - p[PARENT_INDEX[j]])
    return out


def wild(rng: np.random.Generator) -> np.ndarray:
    return rng.normal(size=(15, 3))


def random_rigid(rng: np.random.Generator) -> tuple[np.ndarray, float, np.ndarray]:
    """A random rotation (uniform, so large ones included), scale in 0.01-100 and translation."""
    s = 10 ** rng.uniform(-2, 2)
    return Rotation.random(random_state=rng).as_matrix(), s, rng.normal(size=3) * 5 * s


def mirrored(p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Reflect through a random plane and swap the left/right joint *names* (independent of MIRROR_OF)."""
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    c = rng.normal(size=3)
    reflected = p - 2.0 * np.outer((p - c) @ n, n)
    by_name = dict(zip(JOINT_NAMES, reflected, strict=True))
    return np.array([by_name[_swap_side(name)] for name in JOINT_NAMES])


def _swap_side(name: str) -> str:
    return name.replace("left_", "@").replace("right_", "left_").replace("@", "right_")


def chest_frame(p: np.ndarray) -> np.ndarray:
    """(3, 3) columns x, y, z of the skeleton's own chest frame: z along pelvis -> neck, y the part of the
    shoulder line (right -> left) perpendicular to it, x = y × z (forward)."""
    z = p[J.NECK] - p[J.PELVIS]
    z /= np.linalg.norm(z)
    s = p[J.LEFT_SHOULDER] - p[J.RIGHT_SHOULDER]
    y = s - (s @ z) * z
    y /= np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])


def arm_directions_in_chest(p: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """Unit upper-arm and forearm directions of one arm of a skeleton, in its own chest frame."""
    s, e, w = (J[f"{side.upper()}_{n}"] for n in ("SHOULDER", "ELBOW", "WRIST"))
    f = chest_frame(p)
    upper, fore = (p[e] - p[s]) @ f, (p[w] - p[e]) @ f
    return upper / np.linalg.norm(upper), fore / np.linalg.norm(fore)


def angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors (rad), atan2 form."""
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))


def wrapped_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| of joint angles, modulo 2 pi."""
    return np.abs((np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi)


def cmu_skeletons() -> list[np.ndarray]:
    return [p for _, p in read_skeleton_file(CMU_SKELETONS)]


def closed_form_candidates(p: np.ndarray, side: str) -> list[np.ndarray]:
    """In-limit 7-vectors (wrist 0) among the closed-form arm solutions for a skeleton's arm directions in
    its own chest frame; empty when YuMi cannot take the pose without clipping (the mapping's slow path)."""
    sl = arm_slice(side)
    upper, fore = arm_directions_in_chest(p, side)
    out = []
    for cand in aim_arm(arm_geometry(side), upper, fore):
        q = np.concatenate([cand, np.zeros(3)])
        if np.all(q >= LOWER_RAD[sl]) and np.all(q <= UPPER_RAD[sl]):
            out.append(q)
    return out


def limit_margin(q: np.ndarray, side: str) -> float:
    """Smallest distance of a 7-vector to its limits as a fraction of each range (docs/mapping.md)."""
    lo, hi = LOWER_RAD[arm_slice(side)], UPPER_RAD[arm_slice(side)]
    return float(np.min(np.minimum(q - lo, hi - q) / (hi - lo)))


def is_reachable(p: np.ndarray) -> bool:
    return all(closed_form_candidates(p, side) for side in ("left", "right"))


def has_margin_tie(p: np.ndarray, tol: float = 1e-9) -> bool:
    """Two distinct in-limit solutions of one arm share the largest margin (within ``tol``): the documented
    choice rule does not decide between them."""
    for side in ("left", "right"):
        cands = closed_form_candidates(p, side)
        margins = sorted((limit_margin(q, side) for q in cands), reverse=True)
        if len(margins) >= 2 and margins[0] - margins[1] < tol:
            return True
    return False


def hand_points(side: str, wrist: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(3, 3) index, pinky, thumb of a hand with ``frame`` (columns x = direction, y, z = palm normal) at
    ``wrist``: index and pinky either side of the direction, the thumb on the thumb side (+y for the left
    hand, -y for the right, docs/mapping.md); the same rule as tests/twins/human/test_hands.py."""
    x, y, _ = frame.T
    thumb_side = y if side == "left" else -y
    return np.array([wrist + 0.15 * x + 0.03 * thumb_side, wrist + 0.14 * x - 0.03 * thumb_side,
                     wrist + 0.06 * x + 0.05 * thumb_side])  # fmt: skip
