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
   tightest up). If none is within limits (YuMi cannot reach the pose), clip each candidate to its
   limits and refine it by a bounded minimisation of the Bezier-sample distance (projected
   Levenberg–Marquardt over joints 1, 2, 7, 3 inside their limits); the best one wins and the joints left
   at a limit are reported as ``saturated`` (the accuracy figures show how far the pose is from the
   person's).
6. Wrist joints 4, 5, 6: where the skeleton has hand points (the twin a hand frame), they turn the flange
   so that its approach axis (tool0 z) points along the person's hand and its x axis along the palm
   normal (``wrist.py``; closed form, within limits, joint 5 reported as saturated where the hand is bent
   beyond its range). An arm without a hand frame keeps ``MappingConfig.wrist_rad`` (default 0, 0, 0:
   hand in line with the forearm), exactly as a 15-joint skeleton always did.

Every returned joint vector is within ABB's limits by construction and checked again before returning.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pose2robot.errors import InvalidInput
from pose2robot.mapping.accuracy import (
    _SAMPLE_WEIGHTS,
    DEFAULT_ARM_LENGTH_CM,
    DEFAULT_D,
    UPPER_ARM_FRACTION,
    Accuracy,
    accuracy,
)
from pose2robot.mapping.ik import ArmGeometry, aim_arm, arm_bones, arm_geometry, pointing_axes
from pose2robot.mapping.wrist import HAND_TO_FLANGE, flange_rotation, solve_wrist
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import ARM_JOINTS, SIDES, HumanJoint
from pose2robot.twins.human.model import HumanTwin, TwinPose
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.twins.yumi.joints import (
    LOWER_RAD,
    UPPER_RAD,
    URDF_JOINT_NAMES,
    arm_slice,
    check_joint_limits,
    limit_violations,
)
from pose2robot.twins.yumi.model import YumiModel
from pose2robot.vecmath import norm3


@dataclass(frozen=True)
class MappingConfig:
    """Options of the mapping. ``wrist_rad``: joints 4, 5, 6 of an arm whose hand is not seen (rad, within
    limits; an arm with a hand frame takes its wrist from the hand)."""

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
    human_hands_chest: dict[str, np.ndarray] = field(default_factory=dict)  # side -> (3, 3) hand frame, chest
    robot_hands_body: dict[str, np.ndarray] = field(default_factory=dict)  # side -> (3, 3) flange as hand frame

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


def chest_hands(twin: TwinPose) -> dict[str, np.ndarray]:
    """Each seen hand's frame (3, 3: direction, y, palm normal) in the twin's chest frame."""
    chest = twin.g[HumanJoint.NECK]
    return {side: chest.T @ frame for side, frame in twin.hand_frames.items()}


def robot_hand_frames(q_rad: np.ndarray, sides: tuple[str, ...] = SIDES) -> dict[str, np.ndarray]:
    """The robot's "hand frames" (yumi_body, 3, 3) of a (14,) joint vector: each flange frame turned into
    hand axes (``R_flange @ HAND_TO_FLANGE.T``: x = approach direction, z = the flange x)."""
    q = np.asarray(q_rad, dtype=float)
    return {side: flange_rotation(arm_geometry(side), q[arm_slice(side)]) @ HAND_TO_FLANGE.T for side in sides}


def map_skeleton(
    skeleton: Skeleton | ArrayLike,
    config: MappingConfig = MappingConfig(),
    twin: HumanTwin | None = None,
    model: YumiModel | None = None,
    q_seed_rad: np.ndarray | None = None,
) -> MappingResult:
    """Map one skeleton to YuMi joint targets; see the module docstring. A (15, 3) array is validated
    here (``Skeleton.of``); a :class:`Skeleton` was validated where it was made. ``q_seed_rad`` (14,): the
    previous frame's joints when mapping a sequence (stays on its solution branch, see ``_choose``); the
    function keeps no state, the caller (``sequences/``) owns the seed."""
    skeleton = Skeleton.of(skeleton)
    twin_pose = correct_twin(skeleton.mirrored() if config.mirror else skeleton, twin)
    return map_twin(twin_pose, config, model, q_seed_rad)


def map_twin(
    twin_pose: TwinPose,
    config: MappingConfig = MappingConfig(),
    model: YumiModel | None = None,
    q_seed_rad: np.ndarray | None = None,
) -> MappingResult:
    """Map an already corrected (or hand-set) human twin pose to YuMi joint targets (``q_seed_rad``: see
    :func:`map_skeleton`)."""
    model = model or YumiModel.default()
    human = chest_arms(twin_pose)
    hands = chest_hands(twin_pose)
    q, saturated = _map_arms(human, config, q_seed_rad, hands)
    robot_arms = robot_arm_bones(q, model)
    robot_hands = robot_hand_frames(q, tuple(hands))
    acc = accuracy(human, robot_arms, config.d, config.arm_length_cm, hands, robot_hands)
    return MappingResult(twin_pose, q, acc, human, robot_arms, saturated, hands, robot_hands)


def map_joints(
    p: Skeleton | ArrayLike, config: MappingConfig = MappingConfig(), q_seed_rad: np.ndarray | None = None
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Only the joints of :func:`map_skeleton` — ``(q (14,) rad, saturated joint names)`` — without the robot
    arms' forward kinematics and the accuracy figures (a sequence needs only the joints, every frame).
    With a seed the refinement of an unreachable pose is capped at ``SEED_REFINE_ITERATIONS`` (see
    ``_choose``); the same answer as ``map_skeleton(p, config, q_seed_rad=...).q_rad``."""
    skeleton = Skeleton.of(p)
    twin_pose = correct_twin(skeleton.mirrored() if config.mirror else skeleton)
    return _map_arms(chest_arms(twin_pose), config, q_seed_rad, chest_hands(twin_pose))


def _map_arms(
    human: dict[str, np.ndarray],
    config: MappingConfig,
    q_seed_rad: np.ndarray | None,
    hands: dict[str, np.ndarray] | None = None,
) -> tuple[np.ndarray, tuple[str, ...]]:
    q = np.zeros(14)
    saturated: list[str] = []
    for side in SIDES:
        geom = arm_geometry(side)
        sl = arm_slice(side)
        d_upper, d_fore = _robot_directions(human[side])
        seed = None if q_seed_rad is None else np.asarray(q_seed_rad, dtype=float)[sl]
        q_arm, clipped = _choose(geom, side, d_upper, d_fore, np.asarray(config.wrist_rad), seed)
        if hands and side in hands:
            wrist_seed = None if seed is None else seed[4:7]
            q_arm[4:7], held = solve_wrist(geom, q_arm[:4], hands[side] @ HAND_TO_FLANGE, wrist_seed)
            clipped = [*clipped, 5] if held else clipped
        q[sl] = q_arm
        saturated += [URDF_JOINT_NAMES[sl][i] for i in clipped]
    # unreachable by construction; a wrong robot command must never leave this function
    check_joint_limits(q, 0.0, "mapping produced out-of-limit targets")
    return q, tuple(saturated)


def robot_arm_bones(q_rad: np.ndarray, model: YumiModel | None = None) -> dict[str, np.ndarray]:
    """Each robot arm's bones (3, 3) in yumi_body for a (14,) joint vector (e.g. a read-back pose)."""
    model = model or YumiModel.default()
    q = np.asarray(q_rad, dtype=float)
    return {
        side: arm_bones(arm_geometry(side).key_points(model.arm_frames(side, q[arm_slice(side)]))) for side in SIDES
    }


def robot_pose_accuracy(result: MappingResult, q_actual_rad: np.ndarray, model: YumiModel | None = None) -> Accuracy:
    """Accuracy type II of a robot pose (e.g. the PLC's read-back) against the mapped human twin (with the
    hand-direction errors where the twin has hands)."""
    hands = result.human_hands_chest
    robot_hands = robot_hand_frames(q_actual_rad, tuple(hands))
    return accuracy(result.human_arms_chest, robot_arm_bones(q_actual_rad, model), hands=hands, other_hands=robot_hands)


def _robot_directions(arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit upper-arm and forearm directions of an arm (3, 3): shoulder, elbow, wrist."""
    u = arm[1] - arm[0]
    f = arm[2] - arm[1]
    return u / norm3(u), f / norm3(f)


def _choose(
    geom: ArmGeometry,
    side: str,
    d_upper: np.ndarray,
    d_fore: np.ndarray,
    wrist: np.ndarray,
    seed: np.ndarray | None = None,
) -> tuple[np.ndarray, list[int]]:
    """The closed-form candidate with the largest limit margin, or — when none is within limits — the
    best reachable pose: each candidate clipped to the limits, then refined by a bounded minimisation of
    the Bezier-sample distance (``_refine``); the best of those.

    With a ``seed`` (7,) — the previous frame's arm joints, for a sequence — the answer stays on the
    seed's branch: an in-limit candidate within ``_SEED_NEAR_RAD`` of the seed is taken as is; otherwise the
    in-limit candidates and the seed refined compete, the lowest Bezier cost wins
    (ties within ``_SEED_COST_TOL_CM2``) and among ties the one nearest the seed; only the seed is refined,
    and for at most ``SEED_REFINE_ITERATIONS`` iterations: the seed is the previous frame's answer, so the
    refinement continues over the frames (the next frame starts where this one stopped) instead of
    converging within one frame."""
    sl = arm_slice(side)
    lo, hi = LOWER_RAD[sl], UPPER_RAD[sl]
    best, best_key = None, None
    clipped_starts, in_limits = [], []
    for cand in aim_arm(geom, d_upper, d_fore):
        q = np.concatenate([cand, wrist])
        if np.all(q >= lo) and np.all(q <= hi):
            in_limits.append(q)
            # margins sorted from the tightest joint up, rounded so that candidates tying on a shared joint
            # (equal to rounding error) are decided by their next-tightest joint, not by rounding
            key = tuple(np.round(np.sort(np.minimum(q - lo, hi - q) / (hi - lo)), 9))
            if best_key is None or key > best_key:
                best, best_key = q, key
        else:
            clipped_starts.append(np.clip(q, lo, hi))
    if seed is not None:
        start = np.concatenate([np.clip(np.asarray(seed, dtype=float)[:4], lo[:4], hi[:4]), wrist])
        nearest = min(in_limits, key=lambda x: float(np.max(np.abs(x[:4] - start[:4]))), default=None)
        if nearest is not None and np.max(np.abs(nearest[:4] - start[:4])) <= _SEED_NEAR_RAD:
            return nearest, []  # an exact answer on the seed's branch: no refinement needed
        refined = _refine(geom, side, start, d_upper, d_fore, SEED_REFINE_ITERATIONS)
        options = [(q, 0.0) for q in in_limits] + [refined]
        floor = min(c for _, c in options)
        near = [q for q, c in options if c <= floor + _SEED_COST_TOL_CM2]
        q = min(near, key=lambda x: float(np.max(np.abs(x[:4] - start[:4]))))
    elif best is not None:
        return best, []
    else:
        q, _ = min((_refine(geom, side, q0, d_upper, d_fore) for q0 in clipped_starts), key=lambda qc: qc[1])
    at_limit = [i for i in range(4) if q[i] <= lo[i] + 1e-6 or q[i] >= hi[i] - 1e-6]
    return q, at_limit


#: Iterations of the seeded refinement per frame (an unreachable pose in a sequence; the stateless mapping
#: without a seed runs to convergence, at most 200). Measured on 19 training takes: docs/motion.md.
SEED_REFINE_ITERATIONS = 4
#: An in-limit closed-form candidate this close to the seed (rad, every joint) is taken without refining.
_SEED_NEAR_RAD = 0.25
#: Two seeded answers whose Bezier costs differ by less than this (cm², summed squared sample distance)
#: count as equally good; the one nearer the seed wins.
_SEED_COST_TOL_CM2 = 1e-6

# The Bezier-sample cost of an arm depends only on its unit axes u (upper arm) and f (forearm): the canonical
# arm is [0, Lu u, Lu u + Lf f], so its samples are a_k u + b_k f (accuracy._SAMPLE_WEIGHTS) and
#   cost = sum_k |a_k (u - u*) + b_k (f - f*)|^2 = |r1|^2 + |r2|^2,  r1 = l11 eu + l21 ef,  r2 = l22 ef,
# with [[A, C], [C, B]] = [[sum a^2, sum ab], [sum ab, sum b^2]] = L L^T (Cholesky).
_A_K = (_SAMPLE_WEIGHTS[:, 1] + _SAMPLE_WEIGHTS[:, 2]) * DEFAULT_ARM_LENGTH_CM * UPPER_ARM_FRACTION
_B_K = _SAMPLE_WEIGHTS[:, 2] * DEFAULT_ARM_LENGTH_CM * (1.0 - UPPER_ARM_FRACTION)
_L = np.linalg.cholesky(np.array([[_A_K @ _A_K, _A_K @ _B_K], [_A_K @ _B_K, _B_K @ _B_K]]))


def _residual(geom: ArmGeometry, x: np.ndarray, d_upper: np.ndarray, d_fore: np.ndarray) -> tuple[np.ndarray, ...]:
    u, f, j_u, j_f = pointing_axes(geom, x)
    eu, ef = u - d_upper, f - d_fore
    r = np.concatenate([_L[0, 0] * eu + _L[1, 0] * ef, _L[1, 1] * ef])
    jac = np.vstack([_L[0, 0] * j_u + _L[1, 0] * j_f, _L[1, 1] * j_f])
    return r, jac


def _refine(
    geom: ArmGeometry, side: str, q0: np.ndarray, d_upper: np.ndarray, d_fore: np.ndarray, max_iter: int = 200
) -> tuple[np.ndarray, float]:
    """Minimise the squared distance between the canonical Bezier samples of the robot arm and of the
    target directions over joints 1, 2, 7, 3 within ABB's limits, from ``q0`` (7,). Returns (q, cost cm²).

    Projected Levenberg–Marquardt on the 6 residuals above with their analytic Jacobian (``ik.pointing_axes``):
    joints at a bound whose gradient points outward are held, the others take the damped Gauss–Newton step,
    clipped to the box. (It replaced L-BFGS-B with finite-difference gradients: 5 forward kinematics of the
    whole arm per iteration plus scipy's per-iteration overhead made an unreachable pose cost ~37 ms for its
    8 refinements; the same optima (to < 3e-7 rad; of two optima with equal cost either may win, as
    before) at about half the time. A sequence passes a seed and
    refines once.)"""
    sl = arm_slice(side)
    lo, hi = LOWER_RAD[sl][:4], UPPER_RAD[sl][:4]
    x = np.clip(np.asarray(q0, dtype=float)[:4], lo, hi)
    r, jac = _residual(geom, x, d_upper, d_fore)
    cost, damping = float(r @ r), 1e-6
    for _ in range(max_iter):
        grad = jac.T @ r
        free = ~(((x <= lo) & (grad > 0)) | ((x >= hi) & (grad < 0)))
        if not free.any() or np.max(np.abs(grad[free])) < 1e-13:
            break
        jf = jac[:, free]
        h = jf.T @ jf
        step = np.zeros(4)
        step[free] = -np.linalg.solve(h + damping * np.diag(np.diag(h) + 1e-12), grad[free])
        x_new = np.clip(x + step, lo, hi)
        r_new, jac_new = _residual(geom, x_new, d_upper, d_fore)
        cost_new = float(r_new @ r_new)
        if cost_new <= cost:
            moved = float(np.max(np.abs(x_new - x)))
            x, r, jac, cost, damping = x_new, r_new, jac_new, cost_new, max(damping / 10.0, 1e-12)
            if moved < 1e-11:
                break
        else:
            damping *= 4.0
            if damping > 1e10:
                break
    out = np.asarray(q0, dtype=float).copy()
    out[:4] = x
    return out, cost
