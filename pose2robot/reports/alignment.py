"""Bringing skeletons of any frame and scale onto the human twin: root, orientation and scale.

A skeleton (15, 3) may come in any rigid frame at any uniform scale (docs/conventions.md). To compare it
joint by joint with another skeleton or with the twin, each is expressed in its **own body frame** and
scaled to the twin's size::

    p_aligned[j] = s · R_body^T (p[j] − p[pelvis]),    s = L_twin / L_p

* ``R_body`` (3, 3): the body (pelvis) frame of the skeleton, columns = its x forward, y left, z up axes
  in the input frame. It is the frame the twin correction computes from the skeleton itself (y along the
  hip line, z in the plane of hip line and spine), taken from ``correct_twin`` so that the definition is
  literally the twin's.
* ``L``: the total length of the 14 segments (parent → child), which does not depend on the pose; so the
  aligned skeleton has the twin's stature (default 1.75 m) whatever units or size it came in.

Root-aligned, orientation from the torso itself (not a Procrustes fit: limb errors are not hidden by a
best-fit rotation), one scale per skeleton.
"""

from __future__ import annotations

import numpy as np

from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import PARENT_INDEX, HumanJoint
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import validate_positions

_CHILD = np.array([j for j, parent in enumerate(PARENT_INDEX) if parent >= 0])
_PARENT = np.array([PARENT_INDEX[j] for j in _CHILD])


def total_segment_length(p: np.ndarray) -> float:
    """Sum of the 14 segment lengths of a (15, 3) skeleton (its units)."""
    return float(np.linalg.norm(p[_CHILD] - p[_PARENT], axis=1).sum())


def body_frame(p: np.ndarray) -> np.ndarray:
    """(3, 3) rotation R_input_body of a (15, 3) skeleton: columns = body x, y, z in the input frame."""
    return correct_twin(p).g[HumanJoint.PELVIS]


def align_to_twin(p: np.ndarray, twin: HumanTwin | None = None) -> np.ndarray:
    """(15, 3) skeleton in its own body frame (origin pelvis), scaled to the twin's total segment length."""
    p = np.asarray(p, dtype=float)
    validate_positions(p)
    twin = twin or HumanTwin.default()
    scale = float(twin.segment_lengths_m.sum()) / total_segment_length(p)
    return scale * (p - p[HumanJoint.PELVIS]) @ body_frame(p)
