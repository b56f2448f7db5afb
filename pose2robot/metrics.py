"""Pose accuracy metrics, one implementation each (pure numpy); each name says what is aligned to what.

The vision evaluation (``vision/training/evaluate.py``, the BlazePose fine-tuning's validation) and the
reports (``reports/evaluation.py``) import this module; it imports only the human twin's frames and the
paper's accuracy (``mapping/accuracy.py``), never vision or reports, so the layers point one way.

**2D** (``(N, 15, 2)`` pixels):

* ``pck``: PCK@a, LSP convention: a joint is correct when its error is below ``a × torso``, ``torso`` =
  distance right shoulder → left hip of the *label*, per image; only labelled-visible joints count.

**3D** (``(N, 15, 3)`` skeletons, same unit; the result is in that unit). Every MPJPE is :func:`mpjpe` —
the mean Euclidean joint error over all 15 joints — of a pair brought together differently:

* ``mpjpe``: no alignment, the arrays are compared as given.
* ``mpjpe_root``: both pelvises at the origin, axes as given (camera axes in the vision evaluation).
* ``pa_mpjpe``: the prediction mapped by the best similarity transform onto the label (Procrustes:
  rotation, uniform scale, translation; Umeyama 1991).
* ``mpjpe_body_frame``: each skeleton in its own body frame (:mod:`pose2robot.twins.human.frames`).
* ``mpjpe_twin_mm`` (:func:`joint_errors_twin`, with errors per joint, segment and joint angle): each
  aligned to the twin (own body frame, scaled to the twin's total segment length,
  :func:`pose2robot.twins.human.frames.align_to_twin`), so any input frame and scale; millimetres.

Where an alignment puts the pelvis at the origin its error is 0 and still counts as one of the 15 joints
(the Human3.6M convention): ``mpjpe_root``, ``mpjpe_body_frame`` and ``mpjpe_twin_mm`` are 14/15 of the mean
over the other joints.

**Accuracy type I** (paper 001, Eqs. 20–21): :func:`type_i`, the ground-truth skeleton's arms (reference)
against a twin's arms, each in its own chest frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pose2robot.mapping.accuracy import DEFAULT_ARM_LENGTH_CM, DEFAULT_D, Accuracy, accuracy
from pose2robot.twins.human.frames import align_to_twin, chest_frame, to_body_frame
from pose2robot.twins.human.joints import ARM_JOINTS, JOINT_NAMES, PARENT_INDEX, HumanJoint
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import validate_positions

J = HumanJoint
#: Joints with one parent segment and exactly one child segment: (joint, child).
ANGLE_JOINTS = (
    (J.LEFT_SHOULDER, J.LEFT_ELBOW),
    (J.LEFT_ELBOW, J.LEFT_WRIST),
    (J.RIGHT_SHOULDER, J.RIGHT_ELBOW),
    (J.RIGHT_ELBOW, J.RIGHT_WRIST),
    (J.LEFT_HIP, J.LEFT_KNEE),
    (J.LEFT_KNEE, J.LEFT_ANKLE),
    (J.RIGHT_HIP, J.RIGHT_KNEE),
    (J.RIGHT_KNEE, J.RIGHT_ANKLE),
)
_NON_ROOT = [j for j in J if PARENT_INDEX[j] >= 0]
_NON_ROOT_PARENT = [PARENT_INDEX[j] for j in _NON_ROOT]


# --- 2D -----------------------------------------------------------------------------------------------


def torso_size_px(keypoints_px: np.ndarray) -> np.ndarray:
    """(N, 15, 2) labels -> (N,) right-shoulder to left-hip distance."""
    return np.asarray(np.linalg.norm(keypoints_px[:, J.RIGHT_SHOULDER] - keypoints_px[:, J.LEFT_HIP], axis=-1))


def pck_hits(pred_px: np.ndarray, label_px: np.ndarray, visible: np.ndarray, alpha: float = 0.2) -> np.ndarray:
    """(N, 15) float: 1 correct, 0 wrong, NaN not counted (joint not visible or degenerate torso)."""
    err = np.linalg.norm(pred_px - label_px, axis=-1)
    thr = alpha * torso_size_px(label_px)[:, None]
    hits: np.ndarray = (err <= thr).astype(np.float64)
    valid = visible.astype(bool) & (thr > 0.0)
    hits[~valid] = np.nan
    return hits


def pck(
    pred_px: np.ndarray,
    label_px: np.ndarray,
    visible: np.ndarray,
    alpha: float = 0.2,
    joints: tuple[J, ...] | None = None,
) -> float:
    """Mean PCK over counted joints (optionally restricted to ``joints``); NaN when none counts."""
    hits = pck_hits(pred_px, label_px, visible, alpha)
    if joints is not None:
        hits = hits[:, list(joints)]
    return float(np.nanmean(hits)) if np.isfinite(hits).any() else float("nan")


# --- 3D -----------------------------------------------------------------------------------------------


def mpjpe(pred: np.ndarray, label: np.ndarray) -> float:
    """Mean per-joint position error of (..., 15, 3) arrays compared as given (no alignment), input unit."""
    return float(np.linalg.norm(np.asarray(pred) - np.asarray(label), axis=-1).mean())


def root_aligned(p: np.ndarray) -> np.ndarray:
    """(..., 15, 3) joints translated so that the pelvis is at the origin (axes unchanged)."""
    return np.asarray(p - p[..., J.PELVIS : J.PELVIS + 1, :])


def mpjpe_root(pred: np.ndarray, label: np.ndarray) -> float:
    """MPJPE with both pelvises at the origin, axes as given ((..., 15, 3), input unit)."""
    return mpjpe(root_aligned(pred), root_aligned(label))


def mpjpe_body_frame(pred: np.ndarray, label: np.ndarray) -> float:
    """MPJPE with each skeleton in its own body frame ((..., 15, 3), input unit)."""
    return mpjpe(to_body_frame(pred), to_body_frame(label))


def procrustes_align(pred: np.ndarray, label: np.ndarray) -> np.ndarray:
    """(J, 3) prediction mapped by the similarity transform minimising its squared distance to ``label``."""
    mu_p, mu_g = pred.mean(axis=0), label.mean(axis=0)
    p, g = pred - mu_p, label - mu_g
    u, s, vt = np.linalg.svd(g.T @ p)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.diag([1.0, 1.0, d])
    rot = u @ fix @ vt
    scale = float((s * np.diag(fix)).sum() / max((p**2).sum(), 1e-12))
    return np.asarray(scale * p @ rot.T + mu_g)


def pa_mpjpe(pred: np.ndarray, label: np.ndarray) -> float:
    """MPJPE after the Procrustes alignment of each prediction onto its label ((N, 15, 3), label unit)."""
    aligned = np.stack([procrustes_align(p, g) for p, g in zip(pred, label, strict=True)])
    return mpjpe(aligned, label)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (deg) between rows of a and b (..., 3)."""
    cos = np.einsum("...i,...i->...", a, b) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.asarray(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def _interior_angles_deg(p: np.ndarray) -> np.ndarray:
    j = np.array([a for a, _ in ANGLE_JOINTS])
    child = np.array([c for _, c in ANGLE_JOINTS])
    parent = np.array([PARENT_INDEX[a] for a, _ in ANGLE_JOINTS])
    return _angle_deg(p[parent] - p[j], p[child] - p[j])


@dataclass(frozen=True)
class JointErrors:
    """Errors of one (15, 3) skeleton against the ground truth, both aligned to the twin; keys are joint names.

    * ``position_mm[j]``: |p̂[j] − ĝ[j]| (mm) for all 15 joints (the pelvis is 0 by construction);
      ``mpjpe_twin_mm`` = their mean.
    * ``segment_direction_deg[j]``: angle between the segment ending at ``j`` (14 segments) in both.
    * ``joint_angle_deg[j]``: |difference| of the interior angle at ``j`` (between the segments to its
      parent and to its one child) for shoulders, elbows, hips and knees — independent of any frame.
    """

    position_mm: dict[str, float]
    segment_direction_deg: dict[str, float]
    joint_angle_deg: dict[str, float]

    @property
    def mpjpe_twin_mm(self) -> float:
        return float(np.mean(list(self.position_mm.values())))

    def to_json(self) -> dict[str, Any]:
        return {
            "mpjpe_twin_mm": self.mpjpe_twin_mm,
            "position_mm": self.position_mm,
            "segment_direction_deg": self.segment_direction_deg,
            "joint_angle_deg": self.joint_angle_deg,
            "mean_segment_direction_deg": float(np.mean(list(self.segment_direction_deg.values()))),
            "mean_joint_angle_deg": float(np.mean(list(self.joint_angle_deg.values()))),
        }


def joint_errors_twin(p: np.ndarray, ground_truth: np.ndarray, twin: HumanTwin | None = None) -> JointErrors:
    """Per-joint errors of two (15, 3) skeletons of any frames and scales, each aligned to the twin."""
    a, g = align_to_twin(p, twin), align_to_twin(ground_truth, twin)
    pos = np.linalg.norm(a - g, axis=1) * 1e3
    seg = _angle_deg(a[_NON_ROOT] - a[_NON_ROOT_PARENT], g[_NON_ROOT] - g[_NON_ROOT_PARENT])
    ang = np.abs(_interior_angles_deg(a) - _interior_angles_deg(g))
    return JointErrors(
        position_mm={JOINT_NAMES[j]: float(pos[j]) for j in J},
        segment_direction_deg={JOINT_NAMES[j]: float(v) for j, v in zip(_NON_ROOT, seg, strict=True)},
        joint_angle_deg={JOINT_NAMES[j]: float(v) for (j, _), v in zip(ANGLE_JOINTS, ang, strict=True)},
    )


# --- accuracy type I ------------------------------------------------------------------------------------


def skeleton_chest_arms(p: np.ndarray) -> dict[str, np.ndarray]:
    """Each arm's shoulder, elbow, wrist (3, 3) of a raw (15, 3) skeleton in its own chest frame (origin neck)."""
    p = np.asarray(p, dtype=float)
    validate_positions(p)
    r_input_chest = chest_frame(p)
    return {side: (p[list(arm)] - p[J.NECK]) @ r_input_chest for side, arm in ARM_JOINTS.items()}


def type_i(
    ground_truth: np.ndarray,
    arms_chest: dict[str, np.ndarray],
    d: float = DEFAULT_D,
    arm_length_cm: float = DEFAULT_ARM_LENGTH_CM,
) -> Accuracy:
    """Accuracy type I: the (15, 3) ground truth's arms (reference, in its own chest frame) against
    ``arms_chest``, a twin's arms in its chest frame (``MappingResult.human_arms_chest``, or
    :func:`skeleton_chest_arms` of an estimate: only segment directions enter, ``canonical_arm``)."""
    return accuracy(skeleton_chest_arms(ground_truth), arms_chest, d, arm_length_cm)
