"""Correct the human twin to a target skeleton with the plane/line rotation theorem (paper 001, §3.2).

Given a target skeleton in any rigid frame and at any scale, find the twin's local rotations so that
every segment of the twin points exactly where the target's segment points, while the twin keeps its own
segment lengths. The rotations are resolved with the theorem (``theorem.py``):

* pelvis (root): the plane of the hip line and the spine; line = hip line (left hip minus right hip).
  The torso frame therefore comes from the skeleton itself.
* spine (segment ending at ``neck``): plane of the spine and the shoulder line; line = spine. This fixes
  the chest frame, in which the arms are later read.
* upper arms / thighs: plane of the limb (upper arm and forearm, thigh and shank); line = the segment.
  The twin's elbow and knee are hinges (``HINGE_AXIS``), so the elbow or knee bend lands on the hinge and
  the forearm or shank needs only a rotation about it, on the flexion side; only a bend within the
  hyperextension range (10°) may instead be read as hyperextension, whichever needs less twist.
  A straight limb (bend below 1e-6 rad) has no plane; the line rotation alone is used.
* every other segment: the line rotation (Eqs. 10–11), i.e. no twist relative to its parent.
* hands (when the skeleton has hand points): the hand frame of ``hands.hand_frame`` relative to the
  forearm segment frame. The twin has no hand segment to correct: the frame is read off the skeleton
  (the twin's forearm points along the skeleton's, so the global hand frame is the skeleton's).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.twins.human.anthropometry import Anthropometry
from pose2robot.twins.human.hands import hand_frame
from pose2robot.twins.human.joints import ARM_JOINTS, PARENT_INDEX, HumanJoint
from pose2robot.twins.human.model import N_JOINTS, HumanTwin, TwinPose
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.twins.human.theorem import frame_from_line_and_plane, line_rotation, plane_line_rotation_from_frame
from pose2robot.vecmath import cross3, norm3, unit

J = HumanJoint
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])

#: Hinge axis (segment frame) of the segment after each limb's proximal segment: a positive rotation
#: about it is elbow flexion (forearm forward) or knee flexion (shank backward).
HINGE_AXIS: dict[int, np.ndarray] = {
    J.LEFT_ELBOW: -_Y,
    J.RIGHT_ELBOW: -_Y,  # upper arm segments; child = wrist (forearm)
    J.LEFT_KNEE: _Y,
    J.RIGHT_KNEE: _Y,  # thigh segments; child = ankle (shank)
}
_HINGE_CHILD: dict[int, HumanJoint] = {
    J.LEFT_ELBOW: J.LEFT_WRIST,
    J.RIGHT_ELBOW: J.RIGHT_WRIST,
    J.LEFT_KNEE: J.LEFT_ANKLE,
    J.RIGHT_KNEE: J.RIGHT_ANKLE,
}
_STRAIGHT = 1e-6
_PARENTS = np.array(PARENT_INDEX[1:])
#: Bends up to this angle may be read as hyperextension (limits.py allows 10° at elbows and knees).
HYPEREXTENSION_DEG = 10.0


def correct_twin(target: Skeleton | ArrayLike, twin: HumanTwin | None = None) -> TwinPose:
    """Twin pose whose segments point along the target skeleton's segments (``TwinPose``).

    The result is expressed in the target's frame with the twin's pelvis on the target's pelvis. A
    :class:`Skeleton` is used as it is (validated where it was made); a (15, 3) array is validated here
    and raises ``InvalidSkeleton`` when malformed or degenerate.
    """
    skeleton = Skeleton.of(target)
    target_p = skeleton.p_m
    twin = twin or HumanTwin.default()
    p_root = target_p[J.PELVIS].copy()
    # only directions matter: work on a centred, unit-size copy so that any finite scale is safe
    centred = target_p - target_p.mean(axis=0)
    target_p = centred / np.max(np.abs(centred))
    o_hat, rest_frames = _rest_planes(twin.anthropometry)
    d = np.zeros((N_JOINTS, 3))
    seg = target_p[1:] - target_p[_PARENTS]
    d[1:] = seg / np.linalg.norm(seg, axis=1, keepdims=True)

    hip_line = target_p[J.LEFT_HIP] - target_p[J.RIGHT_HIP]
    shoulder_line = target_p[J.LEFT_SHOULDER] - target_p[J.RIGHT_SHOULDER]
    g = np.empty((N_JOINTS, 3, 3))
    r_local = np.empty((N_JOINTS, 3, 3))
    g[J.PELVIS] = _plane_line_or_line(rest_frames[J.PELVIS], _Y, hip_line, d[J.NECK])
    r_local[J.PELVIS] = g[J.PELVIS]
    for j in range(1, N_JOINTS):
        parent = PARENT_INDEX[j]

        def g_min(j: int = j, parent: int = parent) -> np.ndarray:
            g_j: np.ndarray = line_rotation(g[parent] @ o_hat[j], d[j]) @ g[parent]
            return g_j

        if j == J.NECK:
            g[j] = _plane_line_or_line(rest_frames[j], o_hat[j], d[j], shoulder_line, fallback=g_min)
        elif j in HINGE_AXIS:
            g[j] = _hinge_frame(rest_frames[j], d[j], d[_HINGE_CHILD[j]], g_min, HINGE_AXIS[j])
        else:
            g[j] = g_min()
        r_local[j] = g[parent].T @ g[j]
    hands = {}
    for side, points in skeleton.hands_m.items():
        wrist = ARM_JOINTS[side][2]
        hands[side] = g[wrist].T @ hand_frame(side, skeleton.p_m[wrist], points)
    return TwinPose(twin, r_local, p_root, hands)


@lru_cache(maxsize=8)
def _rest_planes(anthropometry: Anthropometry) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Unit rest offsets (15, 3) of the twin of ``anthropometry`` (which alone fixes its rest pose) and the
    frames (``theorem.frame_from_line_and_plane``) of the rest planes the theorem starts from: pelvis =
    hip line (y) and spine (z); spine = spine and shoulder line (y); upper arm / thigh = the segment and
    the plane normal to its hinge axis. Read-only; computed once per twin size."""
    offsets = HumanTwin(anthropometry).offsets_m
    o_hat = np.zeros((N_JOINTS, 3))
    o_hat[1:] = unit(offsets[1:])
    frames: dict[int, np.ndarray] = {
        J.PELVIS: frame_from_line_and_plane(_Y, _Z),
        J.NECK: frame_from_line_and_plane(o_hat[J.NECK], _Y),
    }
    for j, hinge in HINGE_AXIS.items():
        frames[j] = frame_from_line_and_plane(o_hat[j], cross3(hinge, o_hat[j]))
    for a in (o_hat, *frames.values()):
        a.setflags(write=False)
    return o_hat, {int(j): f for j, f in frames.items()}


def _plane_line_or_line(
    rest_frame: np.ndarray,
    line_from: np.ndarray,
    line_to: np.ndarray,
    in_plane_to: np.ndarray,
    fallback: Callable[[], np.ndarray] | None = None,
) -> np.ndarray:
    """The theorem (``theorem.plane_line_rotation_from_frame``) from a rest plane (its frame) onto the
    target plane; the line rotation of ``line_from`` alone (or ``fallback()``) when the target plane is
    degenerate (its two directions parallel)."""
    line_to = unit(line_to)
    if norm3(cross3(line_to, in_plane_to)) < _STRAIGHT * norm3(in_plane_to):
        return fallback() if fallback is not None else line_rotation(line_from, line_to)
    return plane_line_rotation_from_frame(rest_frame, line_to, in_plane_to)


def _hinge_frame(
    rest_frame: np.ndarray,
    d_seg: np.ndarray,
    d_child: np.ndarray,
    g_min: Callable[[], np.ndarray],
    hinge: np.ndarray,
) -> np.ndarray:
    """Frame of a proximal limb segment whose hinge axis is normal to the limb's plane.

    ``normal = d_seg × d_child`` puts the bend on the flexion side (elbow: forearm forward, knee: shank
    backward). A bend of at most ``HYPEREXTENSION_DEG`` may also be a hyperextension: there the
    orientation with less twist relative to the parent (``g_min()``) is used. The theorem turns the rest
    plane (``rest_frame``: line = the segment at rest, normal = hinge axis) onto the limb's plane.
    """
    normal = cross3(d_seg, d_child)
    sin_bend = norm3(normal)
    if sin_bend < _STRAIGHT:
        return g_min()
    normal = normal / sin_bend
    bend = np.arctan2(sin_bend, float(d_seg @ d_child))
    if bend <= np.radians(HYPEREXTENSION_DEG) and normal @ (g_min() @ hinge) < 0:
        normal = -normal
    return plane_line_rotation_from_frame(rest_frame, d_seg, cross3(normal, d_seg))
