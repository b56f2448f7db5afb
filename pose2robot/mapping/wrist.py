"""YuMi wrist joints 4, 5, 6 from the person's hand frame, after joints 1, 2, 7, 3 have placed the forearm.

YuMi's wrist is roll-pitch-roll: joint 4 turns about the forearm axis, joint 5 bends, joint 6 turns the
flange about its own axis, and with joints 4-6 at 0 the flange's z axis (ABB tool0's approach direction)
lies along the forearm axis. The hand frame ``H`` (``twins/human/hands.py``: x = hand direction, z = palm
normal), read in the person's chest frame and identified with ``yumi_body`` as the arms are, gives the
flange's target orientation ``R = H @ HAND_TO_FLANGE``: flange z = hand direction, flange x = palm
normal, flange y = -(hand y), for both arms. That pairing was read off the URDF so that a hand in its
anatomical neutral (in line with the forearm, palm towards the inside of the bent elbow, i.e. along the
forearm segment frame's x) needs joints 4-6 = 0: measured on the 100 CMU poses of ``tests/data``, the
flange at joints 4-6 = 0 equals ``H_neutral @ HAND_TO_FLANGE`` exactly (< 1°) on 95 left and 93 right arms
(both elbow branches); the others are poses where the robot's elbow bends the other way than the person's
or YuMi cannot follow. A test checks the neutral hand on reachable poses.

Solution (closed form, Paden-Kahan subproblem 2 on joints 4-5 to point the flange axis, subproblem 1 on
joint 6 for the roll), then every in-limit variant (``q5`` and ``-q5`` with joints 4 and 6 turned by π,
and joints 4 and 6 shifted by ±2π where their ±290° / ±229° ranges allow) is a candidate; the one nearest
the seed (a sequence's previous frame) wins, else the one nearest the hand-in-line pose 0, 0, 0. Where the
hand points more than 138° (joint 5's limit) away from the forearm, the bend is held at its limit, the
flange turned towards the hand as far as it goes and joint 5 reported as saturated.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from pose2robot.mapping.ik import ArmGeometry, rot, subproblem2
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, arm_slice
from pose2robot.twins.yumi.model import YumiModel

_Z = np.array([0.0, 0.0, 1.0])
#: Hand frame -> flange frame: columns are the flange's x, y, z in hand axes (x = palm normal, y = -hand y,
#: z = hand direction); the same for both arms.
HAND_TO_FLANGE = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
HAND_TO_FLANGE.setflags(write=False)


@cache
def _flange_rotation(side: str) -> np.ndarray:
    r: np.ndarray = YumiModel.default().flange[side][:3, :3].copy()
    r.setflags(write=False)
    return r


def forearm_rotation(geom: ArmGeometry, q4: np.ndarray) -> np.ndarray:
    """Rotation (yumi_body) of the link after joint 3 for joints (q1, q2, q7, q3)."""
    g = geom
    r = np.eye(3)
    for k in range(4):
        r = r @ g.R_o[k] @ rot(g.axes[k], float(q4[k]))
    return r


def flange_rotation(geom: ArmGeometry, q7: np.ndarray) -> np.ndarray:
    """Flange (tool0) rotation in yumi_body for an arm's 7 joints (the same product as ``arm_frames``)."""
    g = geom
    r = forearm_rotation(geom, q7)
    for k in range(4, 7):
        r = r @ g.R_o[k] @ rot(g.axes[k], float(q7[k]))
    out: np.ndarray = r @ _flange_rotation(g.side)
    return out


def wrist_candidates(geom: ArmGeometry, q4: np.ndarray, r_target: np.ndarray) -> list[np.ndarray]:
    """(q4, q5, q6) with ``flange_rotation == r_target`` (yumi_body) given joints 1, 2, 7, 3 ``q4``, without
    limit checks; where the flange axis cannot reach the target's exactly, the nearest (subproblem 2's)."""
    g = geom
    w = (forearm_rotation(geom, q4) @ g.R_o[4]).T @ r_target @ _flange_rotation(g.side).T
    # rot(a4, q4) R_o5 rot(a5, q5) R_o6 rot(a6, q6) = w; the flange axis is a6 (+z) in link 6
    a5 = g.R_o[5] @ g.axes[5]
    p = g.R_o[5] @ g.R_o[6] @ g.axes[6]
    out = []
    for t4, t5 in subproblem2(g.axes[4], a5, p, w @ g.axes[6]):
        m = (rot(g.axes[4], t4) @ g.R_o[5] @ rot(g.axes[5], t5) @ g.R_o[6]).T @ w
        out.append(np.array([t4, t5, math.atan2(m[1, 0], m[0, 0])]))
    return out


_SHIFTS = np.array(
    [[s4, 0.0, s6] for s4 in (-2 * math.pi, 0.0, 2 * math.pi) for s6 in (-2 * math.pi, 0.0, 2 * math.pi)]
)


def _variants(q: np.ndarray) -> np.ndarray:
    """(18, 3): the same flange orientation as ``q`` — itself and (q4 + π, -q5, q6 + π), each with q4 and q6
    wrapped to [-π, π) and shifted by -2π, 0, 2π."""
    base = np.array([q, [q[0] + math.pi, -q[1], q[2] + math.pi]])
    base[:, [0, 2]] = (base[:, [0, 2]] + math.pi) % (2 * math.pi) - math.pi
    out: np.ndarray = (base[:, None, :] + _SHIFTS[None]).reshape(-1, 3)
    return out


def solve_wrist(
    geom: ArmGeometry, q4: np.ndarray, r_target: np.ndarray, seed: np.ndarray | None = None
) -> tuple[np.ndarray, bool]:
    """Joints (q4, q5, q6) within limits pointing the flange like ``r_target`` (module docstring), and
    whether joint 5 had to be held at a limit (the target is beyond it)."""
    sl = arm_slice(geom.side)
    lo, hi = LOWER_RAD[sl][4:], UPPER_RAD[sl][4:]
    ref = np.zeros(3) if seed is None else np.asarray(seed, dtype=float)
    variants = np.concatenate([_variants(c) for c in wrist_candidates(geom, q4, r_target)])
    inside = variants[np.all((variants >= lo) & (variants <= hi), axis=1)]
    if len(inside):
        return inside[int(np.argmin(np.sum((inside - ref) ** 2, axis=1)))].copy(), False
    # joint 5 beyond its range on both branches: hold it at a limit, aim and roll as far as possible there
    best: tuple[float, np.ndarray] | None = None
    for q5 in (float(lo[1]), float(hi[1])):
        t = _best_at_bend(geom, q4, r_target, np.array([0.0, q5, 0.0]))
        err = _angle(flange_rotation(geom, np.concatenate([q4, t]))[:, 2], r_target[:, 2])
        if best is None or err < best[0] - 1e-12:
            best = (err, t)
    assert best is not None
    return best[1], True


def _best_at_bend(geom: ArmGeometry, q4: np.ndarray, r_target: np.ndarray, t: np.ndarray) -> np.ndarray:
    """With q5 fixed at ``t[1]``: q4 turning the flange axis towards the target's (subproblem 1 about the
    forearm axis) and q6 for the roll, each moved by 2π into its range if needed."""
    g = geom
    sl = arm_slice(g.side)
    lo, hi = LOWER_RAD[sl][4:], UPPER_RAD[sl][4:]
    w = (forearm_rotation(geom, q4) @ g.R_o[4]).T @ r_target @ _flange_rotation(g.side).T
    v = g.R_o[5] @ rot(g.axes[5], float(t[1])) @ g.R_o[6] @ g.axes[6]
    target = w @ g.axes[6]
    vp, tp = v - v[2] * _Z, target - target[2] * _Z
    t4 = math.atan2(float(_Z @ np.cross(vp, tp)), float(vp @ tp)) if vp @ vp > 1e-12 and tp @ tp > 1e-12 else t[0]
    m = (rot(g.axes[4], t4) @ g.R_o[5] @ rot(g.axes[5], float(t[1])) @ g.R_o[6]).T @ w
    t6 = math.atan2(m[1, 0], m[0, 0])
    out = np.array([t4, float(t[1]), t6])
    for k in (0, 2):
        while out[k] > hi[k]:
            out[k] -= 2 * math.pi
        while out[k] < lo[k]:
            out[k] += 2 * math.pi
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.acos(max(-1.0, min(1.0, c)))
