"""The person's torso frames (docs/conventions.md): body frame, chest frame, and a skeleton on the twin.

Every frame here is a rotation ``R_input_frame`` (3, 3) whose columns are the frame's x, y, z axes in the
skeleton's own (input) frame, so ``(p - origin) @ R_input_frame`` gives coordinates in that frame. All
are right-handed and orthonormal, and move with the skeleton: for ``p' = p @ R.T + t`` (any rotation
``R``) the frame becomes ``R @ R_input_frame`` and the coordinates in it do not change.

* **Body (pelvis) frame**, origin pelvis — the frame of the twin's root (``TwinPose.g[pelvis]``, from the
  plane/line theorem at the pelvis, ``correction.py``)::

      y = unit(p[left_hip] - p[right_hip])          the person's left, exactly along the hip line
      x = unit(y × (p[neck] - p[pelvis]))            forward
      z = x × y                                      up: the spine orthogonalised against the hip line

* **Chest frame**, origin neck — the frame of the twin's spine segment (``TwinPose.g[neck]``), in which
  the arms are read (type I, type II, the arm mapping)::

      z = unit(p[neck] - p[pelvis])                  exactly along the spine
      y = unit(s - (s·z) z),  s = p[left_shoulder] - p[right_shoulder]
      x = y × z                                      forward

* :func:`align_to_twin`: a skeleton in its own body frame, scaled to the twin's size (reports, viewer).
* :func:`facing_axes`: where the torso faces, averaged over hips and shoulders. Not a body frame: the
  renderer uses it to orient capsules and place cameras, where it needs no exact definition.

Why the body frame takes the hip line (and not the spine plus the averaged hip and shoulder lines, which
is about twice as robust to joint noise): it is the twin's root frame, so a skeleton and the twin
corrected to it share one body frame (the viewer overlays them, ``positions_in_body_frame`` reads it).
See docs/conventions.md, "Which body frame".
"""

from __future__ import annotations

import numpy as np

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.joints import PARENT_INDEX, HumanJoint
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import validate_positions

J = HumanJoint
#: Relative size below which a torso line counts as zero, or two torso lines as parallel.
_DEGENERATE = 1e-6
_CHILD = np.array([j for j, parent in enumerate(PARENT_INDEX) if parent >= 0])
_PARENT = np.array([PARENT_INDEX[j] for j in _CHILD])


def _norm(v: np.ndarray) -> np.ndarray:
    return np.asarray(np.linalg.norm(v, axis=-1, keepdims=True))


def _line(p: np.ndarray, a: J, b: J) -> np.ndarray:
    return np.asarray(p[..., a, :] - p[..., b, :])


def _check_shape(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    if p.ndim < 2 or p.shape[-2:] != (len(J), 3):
        raise InvalidSkeleton(f"a skeleton is (..., {len(J)}, 3) joint positions, got shape {p.shape}")
    return p


def body_frame(p: np.ndarray) -> np.ndarray:
    """(..., 15, 3) skeletons in any frame F -> (..., 3, 3) ``R_F_body`` (columns: body x, y, z in F).

    Raises ``InvalidSkeleton`` when the hips or pelvis and neck coincide or the hip line is parallel to
    the spine (relative to their lengths, so any uniform scale gives the same answer).
    """
    p = _check_shape(p)
    hips, spine = _line(p, J.LEFT_HIP, J.RIGHT_HIP), _line(p, J.NECK, J.PELVIS)
    n_hips, n_spine = _norm(hips), _norm(spine)
    if np.any(n_spine <= 0.0) or np.any(n_hips <= _DEGENERATE * n_spine):
        raise InvalidSkeleton("the hips or pelvis and neck coincide: the body frame (hip line, spine) is undefined")
    forward = np.cross(hips, spine)
    n_forward = _norm(forward)
    if np.any(n_forward <= _DEGENERATE * n_hips * n_spine):
        raise InvalidSkeleton("the hip line is parallel to the spine: the body frame (hip line, spine) is undefined")
    y = hips / n_hips
    x = forward / n_forward
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def chest_frame(p: np.ndarray) -> np.ndarray:
    """(..., 15, 3) skeletons in any frame F -> (..., 3, 3) ``R_F_chest`` (columns: chest x, y, z in F).

    Raises ``InvalidSkeleton`` when pelvis and neck or the shoulders coincide, or the shoulder line is
    parallel to the spine.
    """
    p = _check_shape(p)
    spine, shoulders = _line(p, J.NECK, J.PELVIS), _line(p, J.LEFT_SHOULDER, J.RIGHT_SHOULDER)
    n_spine, n_shoulders = _norm(spine), _norm(shoulders)
    if np.any(n_spine <= 0.0) or np.any(n_shoulders <= _DEGENERATE * n_spine):
        raise InvalidSkeleton("the shoulders or pelvis and neck coincide: the chest frame is undefined")
    z = spine / n_spine
    y = shoulders - np.sum(shoulders * z, axis=-1, keepdims=True) * z
    n_y = _norm(y)
    if np.any(n_y <= _DEGENERATE * n_shoulders):
        raise InvalidSkeleton("the shoulder line is parallel to the spine: the chest frame is undefined")
    y = y / n_y
    return np.stack([np.cross(y, z), y, z], axis=-1)


def to_body_frame(p: np.ndarray) -> np.ndarray:
    """(..., 15, 3) joints in any frame -> the same joints in their own body frame (origin pelvis)."""
    p = _check_shape(p)
    return np.asarray((p - p[..., J.PELVIS : J.PELVIS + 1, :]) @ body_frame(p))


def total_segment_length(p: np.ndarray) -> float:
    """Sum of the 14 segment lengths (parent -> child) of a (15, 3) skeleton, in its units."""
    return float(np.linalg.norm(p[_CHILD] - p[_PARENT], axis=1).sum())


def align_to_twin(p: np.ndarray, twin: HumanTwin | None = None) -> np.ndarray:
    """(15, 3) skeleton of any frame and scale -> its own body frame (origin pelvis), the twin's size::

        p_aligned[j] = s · R_body^T (p[j] − p[pelvis]),    s = L_twin / L_p

    with ``L`` the total segment length (:func:`total_segment_length`, pose-independent), so the result
    has the twin's stature whatever units or size the skeleton came in. Root and orientation come from
    the torso itself (not a Procrustes fit, so limb errors are not hidden by a best-fit rotation).
    """
    p = np.asarray(p, dtype=float)
    validate_positions(p)
    twin = twin or HumanTwin.default()
    scale = float(twin.segment_lengths_m.sum()) / total_segment_length(p)
    return scale * to_body_frame(p)


def facing_axes(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Approximate (forward, left, up) unit axes of a (15, 3) skeleton, any frame: up along the spine,
    left from the hip and shoulder lines added and orthogonalised against up. Never raises (tiny
    lengths are clamped): for rendering only, not a body frame."""
    up = p[J.NECK] - p[J.PELVIS]
    up /= max(np.linalg.norm(up), 1e-9)
    left = (p[J.LEFT_HIP] - p[J.RIGHT_HIP]) + (p[J.LEFT_SHOULDER] - p[J.RIGHT_SHOULDER])
    left = left - np.dot(left, up) * up
    left /= max(np.linalg.norm(left), 1e-9)
    return np.cross(left, up), left, up
