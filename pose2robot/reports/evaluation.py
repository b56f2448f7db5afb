"""Figures of one transfer against an optional ground-truth skeleton (paper 001, §4), from :mod:`pose2robot.metrics`.

* **Accuracy type II** (Eq. 22): the human twin's arms vs the robot's arms — ``transfer.mapping.accuracy``
  (``mapping/accuracy.py``; both arms in corresponding frames, the twin's chest frame and ``yumi_body``).
* **Accuracy type I** (Eqs. 20–21): ``metrics.type_i``, the ground-truth skeleton's arms vs the human
  twin's arms, each in its *own* chest frame (``twins/human/frames.py``), compared with the same function
  and constants as type II.
* **Joint errors** (``metrics.joint_errors_twin``) of a skeleton against the ground truth, both aligned
  to the twin (own body frame, origin pelvis, scaled to the twin's total segment length): per joint
  position (mm) and ``mpjpe_twin_mm``, segment directions and interior joint angles (deg).

  Both the mapped input skeleton (the estimate, or the given skeleton) and the twin are compared. With
  ``mirror`` the twin was corrected to the reflected skeleton, so it is compared with the reflected
  ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pose2robot.mapping.accuracy import Accuracy
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.metrics import JointErrors, joint_errors_twin, type_i
from pose2robot.twins.human.skeleton import mirror_skeleton, validate_positions

DEFAULT_CONFIG = MappingConfig()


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
                "total segment length; mpjpe_twin_mm over all 15 joints (the pelvis is 0)",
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
        type_i=type_i(gt_twin_side, transfer.mapping.human_arms_chest, config.d, config.arm_length_cm),
        skeleton_errors=None if skeleton is None else joint_errors_twin(skeleton, gt, twin.twin),
        twin_errors=joint_errors_twin(twin.p_m, gt_twin_side, twin.twin),
    )
