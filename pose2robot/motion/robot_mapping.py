"""The per-frame mapping of a sequence for each robot profile, warm-started: the frame mapping that
``sequences.temporal.SequenceMapper`` wraps (its filter and rate limit then use the same robot's limits).

* **YuMi**: unchanged, the twin + Bezier mapping (paper 001, seeded by ``retarget._choose``) or paper 000's
  Euler mapping for the YuMi (``--mapping euler``).
* **InMoov / NAO**: the profile's own closed-form mapping (InMoov: paper 000's Euler mapping; NAO: arm
  aiming; ``robots/inmoov.py``, ``robots/nao.py``), stateless, made warm-started here as the YuMi's is.
  A closed form has no memory, so where a pose is ambiguous it can flip between branches from one frame to
  the next: NAO's shoulder pitch when the upper arm points sideways with the roll at its limit (±90°), its
  elbow yaw when the forearm's direction crosses ±180° beyond the ±119.5° limit, InMoov's shoulder when the
  clipped Euler solution changes. With the previous frame's joints as seed, per arm: if the stateless answer
  is within :data:`SEED_NEAR_RAD` of the seed on every arm joint it is taken as is; otherwise the seed is
  refined (projected Gauss-Newton on the arm's upper-arm and forearm directions against the twin's,
  :data:`SEED_REFINE_ITERATIONS` iterations, every iterate clipped into the limits) and competes with the stateless
  answer: the refined seed wins unless the stateless answer's direction cost is lower by more than
  :data:`SEED_COST_TIE` (so a real branch change still happens when the seed cannot follow the person).
  The rate limit downstream (``SequenceMapper``: no joint moves more than v_max dt per frame) holds either way.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.robots import get_profile
from pose2robot.robots.base import RobotProfile
from pose2robot.sequences.temporal import FrameMapping, SequenceMapper, TemporalConfig
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.skeleton import mirror_skeleton

#: An arm whose stateless answer is this close to the seed (max over its joints, rad) is not refined.
SEED_NEAR_RAD = 0.5
#: Gauss-Newton iterations of one seed refinement (each: 1 + n_arm_joints forward kinematics + 1 trial).
SEED_REFINE_ITERATIONS = 3
#: Direction costs (sum of squared unit-vector differences of upper arm and forearm) within this are a tie:
#: (2 sin 1°)^2, a 2° difference on one bone.
SEED_COST_TIE = (2.0 * np.sin(np.deg2rad(1.0))) ** 2


def _arm_joints(profile: RobotProfile) -> dict[str, np.ndarray]:
    """The joints that move each arm's upper arm and forearm (shoulder x 3 or 2, elbow x 1 or 2)."""
    if profile.name == "inmoov":
        from pose2robot.robots.inmoov import arm_joint_names
    else:
        from pose2robot.robots.nao import arm_joint_names
    names = list(profile.joint_names)
    return {side: np.array([names.index(n) for n in arm_joint_names(side)[:4]]) for side in ("left", "right")}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _directions(arm: np.ndarray) -> np.ndarray:
    """(6,) unit upper arm and forearm directions of a (3, 3) shoulder / elbow / wrist."""
    return np.concatenate([_unit(arm[1] - arm[0]), _unit(arm[2] - arm[1])])


class WarmProfileMapping:
    """A humanoid profile's mapping as a warm-started :data:`FrameMapping` (module doc); counts how often it
    refined (``refined``) and how often the refined seed was kept over the stateless answer (``kept_seed``)."""

    def __init__(self, profile: RobotProfile, mirror: bool = False) -> None:
        if profile.name == "yumi":
            raise InvalidInput("the YuMi's sequence mapping is bezier_mapping / euler_mapping (seeded already)")
        self.profile, self.mirror = profile, mirror
        self._arms = _arm_joints(profile)
        self.refined = 0
        self.kept_seed = 0

    def __call__(self, p: np.ndarray, q_seed: np.ndarray | None) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        result = self.profile.map_twin(correct_twin(mirror_skeleton(p) if self.mirror else p))
        q = np.array(result.q_rad, dtype=float)
        if q_seed is None:
            return q
        seed = np.asarray(q_seed, dtype=float)
        for side, idx in self._arms.items():
            if np.max(np.abs(q[idx] - seed[idx])) <= SEED_NEAR_RAD:
                continue
            self.refined += 1
            human = _directions(result.human_arms_chest[side])
            cost = self._cost_fn(q, idx, side, human)
            x_seed = self._refine(cost, seed[idx], idx)
            r_new, r_seed = cost(q[idx]), cost(x_seed)
            if float(r_seed @ r_seed) <= float(r_new @ r_new) + SEED_COST_TIE:
                q[idx] = x_seed
                self.kept_seed += 1
        return q

    def _cost_fn(
        self, q: np.ndarray, idx: np.ndarray, side: str, human: np.ndarray
    ) -> Callable[[np.ndarray], np.ndarray]:
        base = q.copy()

        def residual(x: np.ndarray) -> np.ndarray:
            trial = base.copy()
            trial[idx] = x
            return _directions(self.profile.arm_bones(trial)[side]) - human

        return residual

    def _refine(self, residual: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Projected, damped Gauss-Newton from the seed (forward-difference Jacobian); never leaves the limits."""
        lo, hi = self.profile.lower_rad[idx], self.profile.upper_rad[idx]
        x = np.clip(x0, lo, hi)
        r = residual(x)
        h = 1e-6
        for _ in range(SEED_REFINE_ITERATIONS):
            jac = np.empty((len(r), len(x)))
            for k in range(len(x)):
                e = np.zeros(len(x))
                e[k] = h if x[k] + h <= hi[k] else -h
                jac[:, k] = (residual(x + e) - r) / e[k]
            dx = np.linalg.solve(jac.T @ jac + 1e-4 * np.eye(len(x)), -jac.T @ r)
            trial = np.clip(x + dx, lo, hi)
            r_trial = residual(trial)
            if float(r_trial @ r_trial) >= float(r @ r):
                break
            x, r = trial, r_trial
        return x


def frame_mapping(robot: str, mirror: bool = False, mode: str | None = None) -> FrameMapping:
    """The sequence mapping of ``robot``; ``mode`` (YuMi only): ``bezier`` (default) or ``euler``."""
    if robot == "yumi":
        from pose2robot.mapping.retarget import MappingConfig
        from pose2robot.mapping.yumi_euler import euler_mapping
        from pose2robot.sequences.temporal import bezier_mapping

        factory = euler_mapping if mode == "euler" else bezier_mapping
        return factory(MappingConfig(mirror=mirror))
    return WarmProfileMapping(get_profile(robot), mirror)


def sequence_mapper(
    robot: str,
    *,
    mirror: bool = False,
    mode: str | None = None,
    q_initial_rad: np.ndarray | None = None,
    config: TemporalConfig | None = None,
) -> SequenceMapper:
    """A :class:`SequenceMapper` for ``robot``: its mapping, and its position range and velocity limits for
    the filter clip and the rate limit (YuMi: exactly the mapper used before robots had profiles)."""
    mapping = frame_mapping(robot, mirror, mode)
    profile = None if robot == "yumi" else get_profile(robot)
    return SequenceMapper(mapping, config or TemporalConfig(), q_initial_rad=q_initial_rad, robot=profile)
