"""Figures of one transfer against an optional ground-truth skeleton (pure numpy; paper 001, §4).

* **Accuracy type II** (Eq. 22): the human twin's arms vs the robot's arms — ``transfer.mapping.accuracy``
  (``mapping/accuracy.py``; both arms in corresponding frames, the twin's chest frame and ``yumi_body``).
* **Accuracy type I** (Eqs. 20–21): the ground-truth skeleton's arms vs the human twin's arms, each in
  its *own* chest frame, compared with the same function and constants (``accuracy(reference=ground truth,
  other=twin, d, arm_length_cm)``). The ground truth's chest frame is the one the twin correction
  computes from it (z along its spine, y in the plane of spine and shoulder line), its arms are its raw
  joint positions (only their directions enter, ``canonical_arm``).
* **Joint errors** (:class:`JointErrors`) of a skeleton against the ground truth, both aligned by
  ``alignment.align_to_twin`` (own body frame, origin pelvis, scaled to the twin's total segment length):

  - ``position_mm[j] = |p̂[j] − ĝ[j]|`` (mm) for the 14 non-root joints; **MPJPE** = their mean (the root
    is 0 by construction and is left out of the mean);
  - ``segment_direction_deg[j]``: angle between the segment ending at ``j`` in both aligned skeletons;
  - ``joint_angle_deg[j]``: |difference| of the interior angle at ``j`` (between the segments to its
    parent and to its one child) for shoulders, elbows, hips and knees — independent of any frame.

  Both the mapped input skeleton (the estimate, or the given skeleton) and the twin are compared. With
  ``mirror`` the twin was corrected to the reflected skeleton, so it is compared with the reflected
  ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pose2robot.mapping.accuracy import Accuracy, accuracy
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.reports.alignment import align_to_twin
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import ARM_JOINTS, JOINT_NAMES, PARENT_INDEX, SIDES, HumanJoint
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import mirror_skeleton, validate_positions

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
DEFAULT_CONFIG = MappingConfig()


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (deg) between rows of a and b (..., 3)."""
    cos = np.einsum("...i,...i->...", a, b) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _interior_angles_deg(p: np.ndarray) -> np.ndarray:
    j = np.array([a for a, _ in ANGLE_JOINTS])
    child = np.array([c for _, c in ANGLE_JOINTS])
    parent = np.array([PARENT_INDEX[a] for a, _ in ANGLE_JOINTS])
    return _angle_deg(p[parent] - p[j], p[child] - p[j])


@dataclass(frozen=True)
class JointErrors:
    """Errors of one skeleton against the ground truth (module docstring); names are joint names."""

    position_mm: dict[str, float]
    segment_direction_deg: dict[str, float]
    joint_angle_deg: dict[str, float]

    @property
    def mpjpe_mm(self) -> float:
        return float(np.mean(list(self.position_mm.values())))

    def to_json(self) -> dict[str, Any]:
        return {
            "mpjpe_mm": self.mpjpe_mm,
            "position_mm": self.position_mm,
            "segment_direction_deg": self.segment_direction_deg,
            "joint_angle_deg": self.joint_angle_deg,
            "mean_segment_direction_deg": float(np.mean(list(self.segment_direction_deg.values()))),
            "mean_joint_angle_deg": float(np.mean(list(self.joint_angle_deg.values()))),
        }


def joint_errors(p: np.ndarray, ground_truth: np.ndarray, twin: HumanTwin | None = None) -> JointErrors:
    """Compare two (15, 3) skeletons of any frames and scales (module docstring)."""
    a, g = align_to_twin(p, twin), align_to_twin(ground_truth, twin)
    pos = np.linalg.norm(a - g, axis=1) * 1e3
    seg = _angle_deg(
        a[_NON_ROOT] - a[[PARENT_INDEX[j] for j in _NON_ROOT]], g[_NON_ROOT] - g[[PARENT_INDEX[j] for j in _NON_ROOT]]
    )
    ang = np.abs(_interior_angles_deg(a) - _interior_angles_deg(g))
    return JointErrors(
        position_mm={JOINT_NAMES[j]: float(pos[j]) for j in _NON_ROOT},
        segment_direction_deg={JOINT_NAMES[j]: float(v) for j, v in zip(_NON_ROOT, seg, strict=True)},
        joint_angle_deg={JOINT_NAMES[j]: float(v) for (j, _), v in zip(ANGLE_JOINTS, ang, strict=True)},
    )


def skeleton_chest_arms(p: np.ndarray) -> dict[str, np.ndarray]:
    """Each arm's shoulder, elbow, wrist (3, 3) of a raw skeleton in its own chest frame (origin neck)."""
    p = np.asarray(p, dtype=float)
    validate_positions(p)
    chest = correct_twin(p).g[J.NECK]
    return {side: (p[list(ARM_JOINTS[side])] - p[J.NECK]) @ chest for side in SIDES}


def type_i(
    ground_truth: np.ndarray, twin_arms_chest: dict[str, np.ndarray], config: MappingConfig = DEFAULT_CONFIG
) -> Accuracy:
    """Accuracy type I: ground-truth arms (reference) vs the twin's arms, each in its own chest frame.
    ``ground_truth`` is reflected first when ``config.mirror`` (the twin was corrected to the reflection)."""
    gt = mirror_skeleton(ground_truth) if config.mirror else np.asarray(ground_truth, dtype=float)
    return accuracy(skeleton_chest_arms(gt), twin_arms_chest, config.d, config.arm_length_cm)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A transfer's figures: type II always; with ground truth also type I and joint errors of the
    mapped input skeleton (``skeleton_errors``; None for hand-set twins) and of the twin."""

    transfer: Any
    config: MappingConfig
    ground_truth_m: np.ndarray | None = None
    type_i: Accuracy | None = None
    skeleton_errors: JointErrors | None = None
    twin_errors: JointErrors | None = None

    @property
    def type_ii(self) -> Accuracy:
        return self.transfer.mapping.accuracy

    def to_json(self) -> dict[str, Any]:
        def opt(x: Any) -> Any:
            return None if x is None else x.to_json()

        return {
            "accuracy": {
                "type_i": opt(self.type_i),
                "type_ii": self.type_ii.to_json(),
                "units": "%",
                "d": self.config.d,
                "arm_length_cm": self.config.arm_length_cm,
            },
            "errors_vs_ground_truth": None
            if self.ground_truth_m is None
            else {
                "alignment": "each skeleton in its own body frame (origin pelvis), scaled to the twin's "
                "total segment length; MPJPE over the 14 non-root joints",
                "skeleton": opt(self.skeleton_errors),
                "twin": opt(self.twin_errors),
            },
        }


def evaluate(
    transfer: Any, ground_truth_m: np.ndarray | None = None, config: MappingConfig = DEFAULT_CONFIG
) -> Evaluation:
    """Figures of a ``pipeline.Transfer`` mapped with ``config`` (its ``mirror`` matters)."""
    if ground_truth_m is None:
        return Evaluation(transfer, config)
    gt = np.asarray(ground_truth_m, dtype=float)
    validate_positions(gt)
    twin = transfer.mapping.twin
    gt_twin_side = mirror_skeleton(gt) if config.mirror else gt
    skeleton = None
    if transfer.estimate is not None:
        skeleton = np.asarray(transfer.estimate.joints_body_m)
    elif transfer.skeleton is not None:
        skeleton = np.asarray(transfer.skeleton)
    return Evaluation(
        transfer,
        config,
        gt,
        type_i=type_i(gt, transfer.mapping.human_arms_chest, config),
        skeleton_errors=None if skeleton is None else joint_errors(skeleton, gt, twin.twin),
        twin_errors=joint_errors(twin.p_m, gt_twin_side, twin.twin),
    )
