"""Closed-form pointing of a YuMi arm: which joint angles make its links point along given directions.

The YuMi arm (chain 1, 2, 7, 3, 4, 5, 6) has two "pointing pairs": joints 1-2 aim the upper arm, whose
axis is joint 7's axis, and joints 7-3 aim the forearm, whose axis is joint 4's axis. Each pair is
Paden–Kahan subproblem 2 — two successive rotations about known axes carrying a vector onto a target
direction — with up to two solutions, so an arm has up to four (q1, q2, q7, q3) candidates, found in
closed form.

The robot arm's "bones" are these link axes (the upper arm is the joint-7 axis, the forearm the joint-4
axis); YuMi's links are offset from each other by 30 mm at the shoulder and ~41 mm at the elbow, so the
key points (:meth:`ArmGeometry.key_points`) sit on the axes: shoulder = the point of the joint-7 axis
level with joint 2, two elbow points = the points of either axis level with joint 3, wrist = the point
of the forearm axis level with joint 5 (it does not move with joints 4, 5, 6). :func:`arm_bones` turns
them into a shoulder-elbow-wrist polyline along the two axes, which is what curves are built from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from pose2robot.twins.yumi.joints import arm_slice
from pose2robot.twins.yumi.model import YumiModel

_EPS = 1e-12


def rot(axis: np.ndarray, theta: float) -> np.ndarray:
    """Rodrigues rotation matrix about a unit axis."""
    kx, ky, kz = (float(a) for a in axis)
    s, c = math.sin(theta), math.cos(theta)
    v = 1.0 - c  # R = I + s K + v K^2, written out (numpy on 3x3 costs more than the arithmetic)
    return np.array(
        [
            [c + v * kx * kx, v * kx * ky - s * kz, v * kx * kz + s * ky],
            [v * kx * ky + s * kz, c + v * ky * ky, v * ky * kz - s * kx],
            [v * kx * kz - s * ky, v * ky * kz + s * kx, c + v * kz * kz],
        ]
    )


# The subproblems run on plain Python floats: on single 3-vectors that is several times faster than numpy.
_Vec = tuple[float, float, float]


def _dot(a: _Vec, b: _Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: _Vec, b: _Vec) -> _Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _vec(v: np.ndarray) -> _Vec:
    return (float(v[0]), float(v[1]), float(v[2]))


def _sp1(w: _Vec, p: _Vec, q: _Vec) -> float:
    wp, wq = _dot(w, p), _dot(w, q)
    pp = (p[0] - w[0] * wp, p[1] - w[1] * wp, p[2] - w[2] * wp)
    qp = (q[0] - w[0] * wq, q[1] - w[1] * wq, q[2] - w[2] * wq)
    if _dot(pp, pp) < _EPS or _dot(qp, qp) < _EPS:
        return 0.0
    return math.atan2(_dot(w, _cross(pp, qp)), _dot(pp, qp))


def subproblem2(w1: np.ndarray, w2: np.ndarray, p: np.ndarray, q: np.ndarray) -> list[tuple[float, float]]:
    """All (θ1, θ2) with ``rot(w1, θ1) @ rot(w2, θ2) @ p == q`` (|p| == |q|, w1 not parallel to w2).

    Paden–Kahan: the intermediate vector ``c = rot(w2, θ2) p = rot(w1, -θ1) q`` is
    ``α w1 + β w2 ± γ (w1 × w2)``; then each angle is subproblem 1 (``_sp1``). When no exact solution exists the
    closest one (γ² clipped at 0) is returned.
    """
    w1v, w2v, pv, qv = _vec(w1), _vec(w2), _vec(p), _vec(q)
    c12 = _dot(w1v, w2v)
    denom = c12 * c12 - 1.0
    alpha = (c12 * _dot(w2v, pv) - _dot(w1v, qv)) / denom
    beta = (c12 * _dot(w1v, qv) - _dot(w2v, pv)) / denom
    n = _cross(w1v, w2v)
    gamma2 = (_dot(pv, pv) - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / _dot(n, n)
    gammas = (0.0,) if gamma2 <= 1e-14 else (math.sqrt(gamma2), -math.sqrt(gamma2))
    out = []
    for g in gammas:
        c = (
            alpha * w1v[0] + beta * w2v[0] + g * n[0],
            alpha * w1v[1] + beta * w2v[1] + g * n[1],
            alpha * w1v[2] + beta * w2v[2] + g * n[2],
        )
        out.append((_sp1(w1v, c, qv), _sp1(w2v, pv, c)))
    return out


@dataclass(frozen=True, eq=False)
class ArmGeometry:
    """Constant transforms of one arm, from the YuMi twin (origin rotations R_o, offsets t_o, axes)."""

    side: str
    R_o: np.ndarray  # (7, 3, 3)
    t_o: np.ndarray  # (7, 3)
    axes: np.ndarray  # (7, 3)
    upper_dir_link2: np.ndarray  # joint-7 axis in the joint-2 frame
    fore_dir_link4: np.ndarray  # joint-4 axis in the joint-3 frame
    sp_shoulder: tuple[np.ndarray, np.ndarray]  # (2nd axis, pointed vector) of the joints 1-2 subproblem
    sp_elbow: tuple[np.ndarray, np.ndarray]  # (2nd axis, pointed vector) of the joints 7-3 subproblem
    key_offsets: np.ndarray  # (4, 3): shoulder (link2), elbow on upper arm (link3) / forearm (link4), wrist (link5)

    @classmethod
    def of(cls, model: YumiModel, side: str) -> ArmGeometry:
        specs = model.joints[arm_slice(side)]
        R_o = np.stack([s.origin[:3, :3] for s in specs])
        t_o = np.stack([s.origin[:3, 3] for s in specs])
        axes = np.stack([s.axis for s in specs])
        upper = R_o[2] @ axes[2]
        fore = R_o[4] @ axes[4]
        # shoulder: foot of the joint-2 origin on the joint-7 axis (line through t_o[2] along `upper`)
        shoulder = t_o[2] - upper * (upper @ t_o[2])
        # elbow: the points of both axes level with the joint-3 origin. In link3 the joint-3 origin is
        # t_o[3] and the joint-7 axis runs through 0 along axes[2]; in link4 the joint-3 origin is 0 and
        # the forearm axis runs through t_o[4] along `fore`.
        elbow_upper = axes[2] * (axes[2] @ t_o[3])
        elbow_fore = t_o[4] - fore * (fore @ t_o[4])
        # wrist: the point of the forearm axis (joint-4 axis, through the link5 origin) level with joint 5
        wrist = axes[4] * (axes[4] @ t_o[5])
        key = np.stack([shoulder, elbow_upper, elbow_fore, wrist])
        sp_shoulder = (R_o[1] @ axes[1], R_o[1] @ upper)
        sp_elbow = (R_o[3] @ axes[3], R_o[3] @ fore)
        return cls(side, R_o, t_o, axes, upper, fore, sp_shoulder, sp_elbow, key)

    def key_points(self, frames: np.ndarray) -> np.ndarray:
        """(4, 3) shoulder, elbow on the upper-arm axis, elbow on the forearm axis, wrist (yumi_body),
        from ``arm_frames`` output (8, 4, 4). The two elbow points are 1.4 mm apart when the arm is
        straight and up to ~60 mm apart when it is bent (YuMi's elbow is offset from both axes)."""
        s = frames[1, :3, :3] @ self.key_offsets[0] + frames[1, :3, 3]
        e_up = frames[2, :3, :3] @ self.key_offsets[1] + frames[2, :3, 3]
        e_fore = frames[3, :3, :3] @ self.key_offsets[2] + frames[3, :3, 3]
        w = frames[4, :3, :3] @ self.key_offsets[3] + frames[4, :3, 3]
        return np.stack([s, e_up, e_fore, w])


def arm_bones(key_points: np.ndarray) -> np.ndarray:
    """(3, 3) shoulder, elbow, wrist of the robot arm as bones along its upper-arm and forearm axes.

    The elbow offset is removed: the forearm bone is moved to start where the upper-arm bone ends, so
    the two bones point exactly along the joint-7 and joint-4 axes.
    """
    s, e_up, e_fore, w = key_points
    return np.stack([s, e_up, e_up + (w - e_fore)])


@cache
def arm_geometry(side: str) -> ArmGeometry:
    return ArmGeometry.of(YumiModel.default(), side)


def aim_arm(geom: ArmGeometry, d_upper: np.ndarray, d_fore: np.ndarray) -> list[np.ndarray]:
    """Candidate (q1, q2, q7, q3) that point the robot's upper-arm axis along ``d_upper`` and its
    forearm axis along ``d_fore`` (unit vectors in yumi_body); up to four, not yet limit-checked."""
    g = geom
    candidates = []
    # upper arm: R_o1 rot(a1, q1) R_o2 rot(a2, q2) u = d_upper
    for q1, q2 in subproblem2(g.axes[0], g.sp_shoulder[0], g.sp_shoulder[1], g.R_o[0].T @ d_upper):
        F = g.R_o[0] @ rot(g.axes[0], q1) @ g.R_o[1] @ rot(g.axes[1], q2) @ g.R_o[2]
        # forearm: F rot(a7, q7) R_o3 rot(a3, q3) f = d_fore
        for q7, q3 in subproblem2(g.axes[2], g.sp_elbow[0], g.sp_elbow[1], F.T @ d_fore):
            candidates.append(_wrap(np.array([q1, q2, q7, q3])))
    return candidates


def pointing_axes(geom: ArmGeometry, q4: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Upper-arm axis ``u`` (joint 7) and forearm axis ``f`` (joint 4), unit (3,) in yumi_body, for joints
    (q1, q2, q7, q3), and their Jacobians (3, 4): a revolute joint with world axis ``w`` turns every axis
    after it, so ``du/dq_i = w_i x u`` for q1, q2 (0 for q7, q3) and ``df/dq_i = w_i x f`` for all four.
    The same product of origin rotations as :func:`aim_arm` (and as ``YumiModel.arm_frames``)."""
    g = geom
    r1 = g.R_o[0] @ rot(g.axes[0], q4[0])
    r2 = r1 @ g.R_o[1]
    r7 = r2 @ rot(g.axes[1], q4[1]) @ g.R_o[2]
    r3 = r7 @ rot(g.axes[2], q4[2]) @ g.R_o[3]
    u = r7 @ g.axes[2]
    f = r3 @ rot(g.axes[3], q4[3]) @ g.fore_dir_link4
    w = np.stack([r1 @ g.axes[0], r2 @ g.axes[1], u, r3 @ g.axes[3]], axis=1)  # (3, 4) joint axes
    j_u = _skew(w[:, :2], u)
    return u, f, np.hstack([j_u, np.zeros((3, 2))]), _skew(w, f)


def _skew(w: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Columns w_i x v for the columns of w (3, n): -[v]x @ w (np.cross costs more on tiny arrays)."""
    columns: np.ndarray = np.array([[0.0, v[2], -v[1]], [-v[2], 0.0, v[0]], [v[1], -v[0], 0.0]]) @ w
    return columns


def _wrap(q: np.ndarray) -> np.ndarray:
    return (q + np.pi) % (2.0 * np.pi) - np.pi
