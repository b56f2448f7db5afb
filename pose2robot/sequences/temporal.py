"""Skeleton sequence -> stable YuMi joint sequence: the temporal state around the stateless mapping.

Like dex-retargeting's ``SeqRetargeting`` around its per-frame optimiser, one :class:`SequenceMapper`
owns everything that remembers the past; the per-frame mapping (a :data:`FrameMapping`) is a pure function.
Per frame, with the frame's time step ``dt``:

1. **map, warm-started**: ``q_map = mapping(p, q_seed)``, the seed being the previous frame's mapped joints,
   so the mapping stays on the previous solution branch (``retarget._choose``; no jumps between branches);
2. **filter**: ``q_f = OneEuro(q_map)`` (``one_euro.py``; parameters in docs/motion.md);
3. **rate limit**: ``q = q_prev + clip(q_f - q_prev, -v_max dt, +v_max dt)`` with ``v_max`` ABB's axis speeds
   (``twins/yumi/joints.MAX_SPEED_RAD_S``) times ``speed_fraction``: a joint never moves more than its
   velocity limit x dt per frame. Steps the limiter had to cut are counted (``rate_limited``), not hidden.

A frame without a person (``p is None``) holds the last output and resets nothing.

The mapping mode is a hook: any ``FrameMapping`` ``(p (15, 3), q_seed (14,) | None) -> q (14,) rad within
limits``; :func:`bezier_mapping` is the twin + Bezier mapping of paper 001 (``mapping/retarget.py``).
Paper 000's direct Euler mapping (``yumi_euler.euler_mapping``) plugs in the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.mapping.retarget import MappingConfig, map_joints
from pose2robot.sequences.one_euro import OneEuroConfig, OneEuroFilter
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD, check_joint_limits

#: (p (15, 3) m, q_seed (n,) rad or None) -> q (n,) rad, within the robot's limits (YuMi: n = 14, ABB's).
FrameMapping = Callable[[np.ndarray, np.ndarray | None], np.ndarray]


class JointRange(Protocol):
    """The limits a sequence of another robot is kept in (a ``robots`` profile is one)."""

    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_rad_s: np.ndarray

    def check_limits(self, q_rad: np.ndarray, context: str = "") -> np.ndarray: ...


def bezier_mapping(config: MappingConfig | None = None) -> FrameMapping:
    """The twin + Bezier mapping (paper 001) as a :data:`FrameMapping`."""
    config = config or MappingConfig()

    def mapping(p: np.ndarray, q_seed: np.ndarray | None) -> np.ndarray:
        return map_joints(p, config, q_seed)[0]

    return mapping


@dataclass(frozen=True)
class TemporalConfig:
    """``filter``: One-Euro parameters (None = no filter); ``speed_fraction`` of ABB's axis speeds the rate
    limiter allows (<= 1); ``warm_start``: seed the mapping with the previous frame."""

    filter: OneEuroConfig | None = field(default_factory=OneEuroConfig)
    speed_fraction: float = 1.0
    warm_start: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.speed_fraction <= 1:
            raise InvalidInput(f"speed_fraction must be in (0, 1], got {self.speed_fraction}")


@dataclass(frozen=True, eq=False)
class StepResult:
    """One frame: ``q_map_rad`` the mapping's answer, ``q_filtered_rad`` after the filter, ``q_rad`` the
    output (rate-limited); ``rate_limited`` whether the limiter cut a step this frame. (14,) each."""

    q_map_rad: np.ndarray
    q_filtered_rad: np.ndarray
    q_rad: np.ndarray
    rate_limited: bool


class SequenceMapper:
    """The temporal state of one sequence (see the module doc). ``q_initial_rad``: the robot's pose before
    the first frame (rate limiting starts from it); None = the first frame's mapping is taken as is.
    ``robot``: the limits of another robot than the YuMi (its profile: position range and velocity limits,
    the mapping being that robot's, e.g. ``motion.robot_mapping.profile_mapping``); None = ABB's."""

    def __init__(
        self,
        mapping: FrameMapping | None = None,
        config: TemporalConfig = TemporalConfig(),
        q_initial_rad: np.ndarray | None = None,
        robot: JointRange | None = None,
    ) -> None:
        self.mapping = mapping or bezier_mapping()
        self.config = config
        self._robot = robot
        if robot is None:
            self._lo, self._hi, self._v_max = LOWER_RAD, UPPER_RAD, MAX_SPEED_RAD_S
        else:
            self._lo, self._hi = np.asarray(robot.lower_rad, float), np.asarray(robot.upper_rad, float)
            self._v_max = np.asarray(robot.velocity_rad_s, float)
        self._filter = OneEuroFilter(config.filter) if config.filter is not None else None
        self._q_seed: np.ndarray | None = None
        self._q: np.ndarray | None = None if q_initial_rad is None else np.array(q_initial_rad, dtype=float)
        self.frames = 0
        self.rate_limited = 0

    @property
    def q_rad(self) -> np.ndarray | None:
        return None if self._q is None else self._q.copy()

    def step(self, p: np.ndarray | None, dt_s: float) -> StepResult | None:
        """Advance one frame of ``dt_s`` seconds; None while no frame with a person has been seen."""
        if not dt_s > 0:
            raise InvalidInput(f"frame time step must be > 0 s, got {dt_s}")
        if p is None:
            if self._q is None:
                return None
            return StepResult(self._q.copy(), self._q.copy(), self._q.copy(), False)
        q_map = np.asarray(self.mapping(p, self._q_seed if self.config.warm_start else None), dtype=float)
        if self._robot is None:
            check_joint_limits(q_map, 0.0, "the frame mapping returned out-of-limit joints")
        else:
            self._robot.check_limits(q_map, "the frame mapping returned out-of-limit joints")
        self._q_seed = q_map
        q_f = q_map if self._filter is None else np.clip(self._filter(q_map, dt_s), self._lo, self._hi)
        limited = False
        if self._q is None:
            q = q_f.copy()
        else:
            max_step = self._v_max * self.config.speed_fraction * dt_s
            step = np.clip(q_f - self._q, -max_step, max_step)
            limited = bool(np.any(np.abs(q_f - self._q) > max_step))
            q = np.clip(self._q + step, self._lo, self._hi)
        self._q = q
        self.frames += 1
        self.rate_limited += limited
        return StepResult(q_map, q_f, q.copy(), limited)
