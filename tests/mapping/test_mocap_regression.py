"""Regression on real motion capture: 100 CMU skeletons (tests/data/mocap_skeletons_cmu.jsonl, built by
scripts/make_test_skeletons.py from 24 CMU takes via the iClone CC rig).

CMU acknowledgement: the data used here was obtained from mocap.cs.cmu.edu; the database was created with
funding from NSF EIA-0196217.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pose2robot.mapping.retarget import MappingConfig, map_skeleton
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, arm_slice
from pose2robot.twins.yumi.model import YumiModel

from .samples import CMU_SKELETONS, angle, arm_directions_in_chest, cmu_skeletons, is_reachable, mirrored


def test_file_is_spread_over_takes_and_frames() -> None:
    rows = [json.loads(line) for line in CMU_SKELETONS.read_text().splitlines()]
    assert 90 <= len(rows) <= 120
    takes = {r["take"] for r in rows}
    assert len(takes) >= 20
    assert all(len({r["frame"] for r in rows if r["take"] == t}) >= 3 for t in takes)
    assert all(r["units"] == "m" and len(r["joints"]) == 15 for r in rows)


@pytest.fixture(scope="module", params=[False, True], ids=["plain", "mirror"])
def mapped(request) -> tuple[list, bool]:
    """All skeletons in plain mode; in mirror mode those the mirrored arms can reach (``is_reachable``
    of our own mirror), which keeps the slow unreachable path to one pass."""
    mirror = request.param
    skeletons = cmu_skeletons()
    if mirror:
        rng = np.random.default_rng(0)
        skeletons = [p for p in skeletons if is_reachable(mirrored(p, rng))]
    return [(p, map_skeleton(p, MappingConfig(mirror=mirror))) for p in skeletons], mirror


def test_all_within_limits_and_finite(mapped) -> None:
    results, _ = mapped
    q = np.array([r.q_rad for _, r in results])
    assert np.all(np.isfinite(q))
    assert np.all(q >= LOWER_RAD) and np.all(q <= UPPER_RAD)
    assert all(r.to_json()["limits_ok"] for _, r in results)
    assert all(np.isfinite(r.accuracy.mean_pct) for _, r in results)


def test_type_ii_median_at_least_99(mapped) -> None:
    results, _ = mapped
    assert np.median([r.accuracy.mean_pct for _, r in results]) >= 99.0


def test_reachable_poses_point_the_robot_along_the_arms(mapped) -> None:
    """Robot joint-7 / joint-4 axes vs the skeleton's own arm directions (own chest frame; the mirrored
    skeleton for mirror mode: the person's right arm drives the robot's left)."""
    results, mirror = mapped
    model = YumiModel.default()
    errors_deg = []
    reachable = [(p, r) for p, r in results if not r.saturated]
    assert len(reachable) >= 80
    for p, r in reachable:
        for side in ("left", "right"):
            frames = model.arm_frames(side, r.q_rad[arm_slice(side)])
            human_side = {"left": "right", "right": "left"}[side] if mirror else side
            upper, fore = arm_directions_in_chest(p, human_side)
            if mirror:  # mirrored skeleton, own chest frame: the lateral (y) component flips sign
                upper, fore = upper * [1, -1, 1], fore * [1, -1, 1]
            errors_deg.append(np.degrees(angle(frames[2, :3, 2], upper)))
            errors_deg.append(np.degrees(angle(frames[4, :3, 2], fore)))
    assert np.median(errors_deg) < 0.01
    assert np.max(errors_deg) < 1e-4
