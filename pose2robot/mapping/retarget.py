"""Skeleton -> human twin -> YuMi twin: the stateless single-pose mapping ``g`` of paper 001 (Eq. 18).

Steps for one skeleton (15, 3), any rigid frame and uniform scale:

1. (``mirror``) reflect the skeleton and swap left/right, so the person's left arm drives the robot's
   right arm (an operator facing the robot sees it move like a mirror image).
2. Correct the human twin to the skeleton (plane/line theorem, ``twins/human/correction.py``).
3. Read each twin arm in the twin's chest frame (the spine segment frame: z along the spine, y along the
   shoulder line, x forward). The chest frame is identified with ``yumi_body`` (x forward, y left, z up),
   so the person's arm directions in their torso frame become the robot arm's directions.
4. Bezier similarity (``bezier.py``, ``accuracy.py``): both arms are brought to one canonical arm (the
   segment directions kept, the upper arm and forearm scaled to fixed lengths), given 7 equidistant
   control points, a 6th-degree Bezier curve and its samples C(k/6). The robot arm follows the human
   arm's curve exactly when its upper-arm axis (joint 7) and forearm axis (joint 4) point along the
   human upper arm and forearm, so the joint angles are solved for those two directions:
5. solve joints 1, 2, 7, 3 in closed form (``ik.py``; up to four candidates). Among candidates within
   ABB's limits take the one with the largest margin to its limits (compared joint by joint from the
   tightest up). If none is within limits (YuMi cannot
   reach the pose), clip each candidate to its limits and refine it by a bounded minimisation of the
   Bezier-sample distance (L-BFGS-B, joints 1, 2, 7, 3 inside their limits); the best one wins and the
   joints left at a limit are reported as ``saturated`` (the accuracy figures show how far the pose is
   from the person's). Wrist joints 4, 5, 6 carry no information in a 15-joint skeleton and are set to
   ``MappingConfig.wrist_rad`` (default 0, 0, 0: hand in line with the forearm).

Every returned joint vector is within ABB's limits by construction and checked again before returning.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from pose2robot.errors import InvalidInput, JointLimitError
from pose2robot.mapping.accuracy import (
    DEFAULT_ARM_LENGTH_CM,
    DEFAULT_D,
    Accuracy,
    accuracy,
    normalised_samples,
)
from pose2robot.mapping.ik import ArmGeometry, aim_arm, arm_bones, arm_geometry
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import ARM_JOINTS, SIDES, HumanJoint
from pose2robot.twins.human.model import HumanTwin, TwinPose
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, URDF_JOINT_NAMES, arm_slice, limit_violations
from pose2robot.twins.yumi.model import YumiModel
from pose2robot.vecmath import norm3


@dataclass(frozen=True)
class MappingConfig:
    """Options of the mapping. ``wrist_rad``: joints 4, 5, 6 of both arms (rad, within limits)."""

    mirror: bool = False
    d: float = DEFAULT_D
    arm_length_cm: float = DEFAULT_ARM_LENGTH_CM
    wrist_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (self.d > 0 and self.arm_length_cm > 0):
            raise InvalidInput(f"d and arm_length_cm must be positive, got {self.d}, {self.arm_length_cm}")
        w = np.asarray(self.wrist_rad, dtype=float)
        q = np.zeros(14)
        q[4:7] = q[11:14] = w
        if w.shape != (3,) or limit_violations(q):
            raise InvalidInput(f"wrist_rad must be 3 finite angles within joints 4, 5, 6 limits, got {self.wrist_rad}")


@dataclass(frozen=True)
class MappingResult:
    twin: TwinPose
    q_rad: np.ndarray  # (14,) canonical YumiJoint order
    accuracy: Accuracy  # type II: twin arms vs robot arms
    human_arms_chest: dict[str, np.ndarray]  # side -> (3, 3) shoulder, elbow, wrist (m, chest frame)
    robot_arms_body: dict[str, np.ndarray]  # side -> (3, 3) bones (ik.arm_bones; m, yumi_body)
    saturated: tuple[str, ...] = field(default=())

    def robot_joints(self) -> dict[str, float]:
        return {name: float(v) for name, v in zip(URDF_JOINT_NAMES, self.q_rad, strict=True)}

    def to_json(self) -> dict[str, Any]:
        return {
            "human_twin": self.twin.to_json(),
            "robot": {"joints": self.robot_joints(), "order": list(URDF_JOINT_NAMES), "units": "rad"},
            "accuracy": {"type_ii": self.accuracy.to_json()},
            "limits_ok": not limit_violations(self.q_rad),
            "saturated": list(self.saturated),
        }


def chest_arms(twin: TwinPose) -> dict[str, np.ndarray]:
    """Each arm's shoulder, elbow, wrist (3, 3) in the twin's chest frame (origin at the neck)."""
    chest = twin.g[HumanJoint.NECK]
    origin = twin.p_m[HumanJoint.NECK]
    return {side: (twin.p_m[list(ARM_JOINTS[side])] - origin) @ chest for side in SIDES}


def map_skeleton(
    skeleton: Skeleton | ArrayLike,
    config: MappingConfig = MappingConfig(),
    twin: HumanTwin | None = None,
    model: YumiModel | None = None,
) -> MappingResult:
    """Map one skeleton to YuMi joint targets; see the module docstring. A (15, 3) array is validated
    here (``Skeleton.of``); a :class:`Skeleton` was validated where it was made."""
    skeleton = Skeleton.of(skeleton)
    twin_pose = correct_twin(skeleton.mirrored() if config.mirror else skeleton, twin)
    return map_twin(twin_pose, config, model)


def map_twin(
    twin_pose: TwinPose, config: MappingConfig = MappingConfig(), model: YumiModel | None = None
) -> MappingResult:
    """Map an already corrected (or hand-set) human twin pose to YuMi joint targets."""
    model = model or YumiModel.default()
    human = chest_arms(twin_pose)
    q = np.zeros(14)
    saturated: list[str] = []
    robot_arms: dict[str, np.ndarray] = {}
    for side in SIDES:
        geom = arm_geometry(side)
        sl = arm_slice(side)
        d_upper, d_fore = _robot_directions(human[side])
        q_arm, clipped = _choose(geom, model, side, d_upper, d_fore, np.asarray(config.wrist_rad))
        q[sl] = q_arm
        saturated += [URDF_JOINT_NAMES[sl][i] for i in clipped]
        robot_arms[side] = arm_bones(geom.key_points(model.arm_frames(side, q_arm)))
    problems = limit_violations(q)
    if problems:  # unreachable by construction; a wrong robot command must never leave this function
        raise JointLimitError("mapping produced out-of-limit targets: " + "; ".join(problems))
    acc = accuracy(human, robot_arms, config.d, config.arm_length_cm)
    return MappingResult(twin_pose, q, acc, human, robot_arms, tuple(saturated))


def robot_arm_bones(q_rad: np.ndarray, model: YumiModel | None = None) -> dict[str, np.ndarray]:
    """Each robot arm's bones (3, 3) in yumi_body for a (14,) joint vector (e.g. a read-back pose)."""
    model = model or YumiModel.default()
    q = np.asarray(q_rad, dtype=float)
    return {
        side: arm_bones(arm_geometry(side).key_points(model.arm_frames(side, q[arm_slice(side)]))) for side in SIDES
    }


def robot_pose_accuracy(result: MappingResult, q_actual_rad: np.ndarray, model: YumiModel | None = None) -> Accuracy:
    """Accuracy type II of a robot pose (e.g. the PLC's read-back) against the mapped human twin."""
    return accuracy(result.human_arms_chest, robot_arm_bones(q_actual_rad, model))


def _robot_directions(arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit upper-arm and forearm directions of an arm (3, 3): shoulder, elbow, wrist."""
    u = arm[1] - arm[0]
    f = arm[2] - arm[1]
    return u / norm3(u), f / norm3(f)


def _choose(
    geom: ArmGeometry, model: YumiModel, side: str, d_upper: np.ndarray, d_fore: np.ndarray, wrist: np.ndarray
) -> tuple[np.ndarray, list[int]]:
    """The closed-form candidate with the largest limit margin, or — when none is within limits — the
    best reachable pose: each candidate clipped to the limits, then refined by a bounded minimisation of
    the Bezier-sample distance (``_refine``); the best of those."""
    sl = arm_slice(side)
    lo, hi = LOWER_RAD[sl], UPPER_RAD[sl]
    best, best_key = None, None
    clipped_starts = []
    for cand in aim_arm(geom, d_upper, d_fore):
        q = np.concatenate([cand, wrist])
        if np.all(q >= lo) and np.all(q <= hi):
            # margins sorted from the tightest joint up, rounded so that candidates tying on a shared joint
            # (equal to rounding error) are decided by their next-tightest joint, not by rounding
            key = tuple(np.round(np.sort(np.minimum(q - lo, hi - q) / (hi - lo)), 9))
            if best_key is None or key > best_key:
                best, best_key = q, key
        else:
            clipped_starts.append(np.clip(q, lo, hi))
    if best is not None:
        return best, []
    with threadpool_limits(limits=1, user_api="blas"):  # tiny problem: BLAS threads only cost time
        refined = [_refine(geom, model, side, q0, d_upper, d_fore) for q0 in clipped_starts]
    q, _ = min(refined, key=lambda qc: qc[1])
    at_limit = [i for i in range(4) if q[i] <= lo[i] + 1e-6 or q[i] >= hi[i] - 1e-6]
    return q, at_limit


def _refine(
    geom: ArmGeometry, model: YumiModel, side: str, q0: np.ndarray, d_upper: np.ndarray, d_fore: np.ndarray
) -> tuple[np.ndarray, float]:
    """Minimise the squared distance between the canonical Bezier samples of the robot arm and of the
    target directions over joints 1, 2, 7, 3 within ABB's limits (L-BFGS-B, from ``q0``)."""
    sl = arm_slice(side)
    bounds = list(zip(LOWER_RAD[sl][:4], UPPER_RAD[sl][:4], strict=True))
    target = normalised_samples(np.stack([np.zeros(3), d_upper, d_upper + d_fore]))
    q = q0.copy()

    def cost(x: np.ndarray) -> float:
        q[:4] = x
        frames = model.arm_frames(side, q)
        u, f = frames[2, :3, 2], frames[4, :3, 2]
        return float(np.sum((normalised_samples(np.stack([np.zeros(3), u, u + f])) - target) ** 2))

    res = minimize(
        cost, q0[:4], method="L-BFGS-B", bounds=bounds, options={"maxiter": 200, "ftol": 1e-15, "gtol": 1e-10}
    )
    out = q0.copy()
    out[:4] = np.clip(res.x, LOWER_RAD[sl][:4], UPPER_RAD[sl][:4])
    return out, float(cost(out[:4]))
