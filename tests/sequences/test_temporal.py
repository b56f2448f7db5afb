"""Sequence mapping: the joints-only entry point and the capped seeded refinement."""

from __future__ import annotations

import numpy as np

from pose2robot.mapping import retarget
from pose2robot.mapping.ik import arm_geometry
from pose2robot.mapping.retarget import MappingConfig, map_joints, map_skeleton
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, arm_slice
from tests.mapping.samples import person_like


def _sequence(n: int, seed: int) -> list[np.ndarray]:
    """Skeletons moving smoothly between random person-like poses (wide spread: many unreachable)."""
    rng = np.random.default_rng(seed)
    keys = [person_like(rng, spread=1.2) for _ in range(4)]
    out = []
    for a, b in zip(keys, keys[1:], strict=False):
        out += [(1 - w) * a + w * b for w in np.linspace(0.0, 1.0, n // 3, endpoint=False)]
    return out


def test_map_joints_is_map_skeleton_without_the_extras() -> None:
    q_seed = None
    for p in _sequence(30, 1):
        for config in (MappingConfig(), MappingConfig(mirror=True)):
            q, saturated = map_joints(p, config, q_seed)
            full = map_skeleton(p, config, q_seed_rad=q_seed)
            np.testing.assert_array_equal(q, full.q_rad)
            assert saturated == full.saturated
        q_seed = q
        assert np.all(q >= LOWER_RAD) and np.all(q <= UPPER_RAD)


def test_capped_refinement_continues_over_frames() -> None:
    """An unreachable pose held still: each frame refines at most SEED_REFINE_ITERATIONS from the previous
    answer, the cost never rises and reaches the converged refinement's cost."""
    side, geom = "left", arm_geometry("left")
    sl = arm_slice(side)
    d_upper = np.array([0.0, 1.0, 0.0])  # straight out to the left and the forearm pointing back
    d_fore = np.array([-1.0, 0.0, 0.0])
    wrist = np.zeros(3)
    start = np.zeros(7)
    _, converged = retarget._refine(geom, side, start, d_upper, d_fore)
    q, costs = start, []
    for _ in range(60):
        q, cost = retarget._refine(geom, side, q, d_upper, d_fore, retarget.SEED_REFINE_ITERATIONS)
        costs.append(cost)
        assert np.all(q[:4] >= LOWER_RAD[sl][:4]) and np.all(q[:4] <= UPPER_RAD[sl][:4])
    assert all(b <= a + 1e-12 for a, b in zip(costs, costs[1:], strict=False))
    assert costs[0] > converged + 1e-6  # one capped frame is not enough here, so the test means something
    assert costs[-1] <= converged + 1e-6
    q_seq, _ = retarget._choose(geom, side, d_upper, d_fore, wrist, q)
    assert np.all(q_seq >= LOWER_RAD[sl]) and np.all(q_seq <= UPPER_RAD[sl])
