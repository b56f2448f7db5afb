"""Properties of ``map_skeleton`` (skeleton -> human twin -> YuMi joint targets).

* invariance to rotating, translating and uniformly scaling the input (≤ 1e-6 rad on all 14 joints),
  also through JSON units cm / mm;
* mirror mode equals mapping a mirrored skeleton (our own mirror: a random plane, names swapped);
* deterministic; every output within ABB's limits and finite, for plausible and wild skeletons;
* for a reachable pose (nothing saturated) the robot's upper-arm axis (joint 7, ``arm_frames`` index 2 z)
  and forearm axis (joint 4, index 4 z) in yumi_body equal the skeleton's upper arm / forearm directions in
  its own chest frame, and the twin's, and accuracy type II is 100 %.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pose2robot.errors import InvalidSkeleton
from pose2robot.mapping.retarget import MappingConfig, chest_arms, map_skeleton
from pose2robot.twins.human.joints import JOINT_NAMES, SIDES
from pose2robot.twins.human.model import HumanTwin
from pose2robot.twins.human.skeleton import read_skeleton_file
from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, URDF_JOINT_NAMES, arm_slice
from pose2robot.twins.yumi.model import YumiModel

from .samples import (
    angle,
    arm_directions_in_chest,
    has_margin_tie,
    is_reachable,
    mirrored,
    person_like,
    random_rigid,
    wild,
    wrapped_diff,
)

INVARIANCE_TOL_RAD = 1e-6
KINDS = {"person": person_like, "wild": wild}


def _poses(seed: int, kind: str, n: int, reachable: bool = True, ties: bool = False) -> list[np.ndarray]:
    """``n`` seeded skeletons of one kind that YuMi can (``reachable``) or cannot reach; with
    ``ties=False`` poses whose arm has two equally good solutions (see ``has_margin_tie``) are left out,
    with ``ties=True`` only those are kept. Reachability is decided by the closed-form solutions alone
    (``samples.is_reachable``), so filtering does not pay for the slow path of unreachable poses."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = KINDS[kind](rng)
        if is_reachable(p) == reachable and (not reachable or has_margin_tie(p) == ties):
            out.append(p)
    return out


def _check_invariance(poses: list[np.ndarray], rng: np.random.Generator, mirror: bool = False) -> None:
    config = MappingConfig(mirror=mirror)
    for p in poses:
        q0 = map_skeleton(p, config).q_rad
        rot, s, t = random_rigid(rng)
        q1 = map_skeleton(s * p @ rot.T + t, config).q_rad
        assert wrapped_diff(q1, q0).max() < INVARIANCE_TOL_RAD, (p.tolist(), rot.tolist(), s, t.tolist())


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("seed", range(3))
def test_invariant_to_rigid_motion_and_scale_reachable(seed: int, kind: str, mirror: bool) -> None:
    _check_invariance(_poses(seed, kind, 25), np.random.default_rng(100 + seed), mirror)


# Former defect, fixed (the test below guards it): retarget._choose picks the in-limit candidate with the largest
# *minimum* normalised margin; when that minimum sits on a joint two candidates share (e.g. the same q3 for both
# shoulder solutions) the margins tie exactly and rounding noise decides, so rotating the input can flip q1 by pi,
# q2's sign and q7 by pi (reachable pose, nothing saturated). ~3.5 % of arms in random poses have such a tie.


@pytest.mark.parametrize("mirror", [False, True])
def test_invariant_to_rigid_motion_when_two_solutions_tie(mirror: bool) -> None:
    rng = np.random.default_rng(500)
    poses = _poses(1, "person", 6, ties=True) + _poses(1, "wild", 6, ties=True)
    for p in poses:  # several motions per pose: a tie broken by rounding flips in some frames only
        _check_invariance([p] * 3, rng, mirror)


def _saturated_pose_and_motion() -> tuple[np.ndarray, list[tuple[np.ndarray, float, np.ndarray]]]:
    """A pose YuMi cannot reach (right joint 2 at its limit): the 193rd ``person_like`` draw of seed 7,
    found by a seeded search; and the 4th and 5th rigid motions of seed 0 (errors 1.3e-6, 1.2e-6 rad)."""
    rng = np.random.default_rng(7)
    for _ in range(193):
        p = person_like(rng)
    motions = np.random.default_rng(0)
    return p, [random_rigid(motions) for _ in range(5)][3:]


# Former defect, fixed (the test below guards it): retarget._refine (L-BFGS-B, default tolerances, maxiter 60) stops
# ~1e-6 rad short of the optimum, so for an unreachable pose the joint targets change by up to ~2e-6 rad when the
# input is rotated (here: right arm, joint 2 saturated; 4 of 10 rigid motions exceed 1e-6 rad)


def test_invariant_to_rigid_motion_saturated() -> None:
    p, motions = _saturated_pose_and_motion()
    r0 = map_skeleton(p)
    assert r0.saturated
    errors = [wrapped_diff(map_skeleton(s * p @ rot.T + t).q_rad, r0.q_rad).max() for rot, s, t in motions]
    assert max(errors) < INVARIANCE_TOL_RAD, errors


@pytest.mark.parametrize("kind", list(KINDS))
def test_invariant_to_rigid_motion_saturated_sample(kind: str) -> None:
    """An unreachable pose (slow path, 20-500 ms each here): still invariant, here to 1e-5 rad."""
    rng = np.random.default_rng(600)
    for p in _poses(2, kind, 1, reachable=False):
        q0 = map_skeleton(p).q_rad
        rot, s, t = random_rigid(rng)
        assert wrapped_diff(map_skeleton(s * p @ rot.T + t).q_rad, q0).max() < 1e-5


@pytest.mark.parametrize("seed", range(3))
def test_units_via_json_cm_and_mm(seed: int, tmp_path) -> None:
    rng = np.random.default_rng(seed)
    p = person_like(rng)
    q_m = map_skeleton(p).q_rad
    for units, factor in (("cm", 100.0), ("mm", 1000.0), ("m", 1.0)):
        path = tmp_path / f"skeleton_{units}.json"
        obj = {"joints": {n: (p[i] * factor).tolist() for i, n in enumerate(JOINT_NAMES)}, "units": units}
        path.write_text(json.dumps(obj))
        [(_, p_read)] = list(read_skeleton_file(path))
        assert np.allclose(p_read, p, rtol=1e-12, atol=1e-15)
        assert wrapped_diff(map_skeleton(p_read).q_rad, q_m).max() < INVARIANCE_TOL_RAD


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("seed", range(3))
def test_mirror_mode_equals_mapping_the_mirrored_skeleton(seed: int, kind: str) -> None:
    rng = np.random.default_rng(200 + seed)
    for p in _poses(seed, kind, 25, reachable=True):
        expected = map_skeleton(mirrored(p, rng)).q_rad
        got = map_skeleton(p, MappingConfig(mirror=True)).q_rad
        assert wrapped_diff(got, expected).max() < INVARIANCE_TOL_RAD


def test_mirror_mode_swaps_the_arms_of_a_symmetric_pose() -> None:
    """Raise only the person's left arm forward: without mirror the robot's left arm moves, with mirror its
    right arm does; the moving arm gets the same joint values either way up to YuMi's left/right symmetry."""
    p = HumanTwin.default().rest_positions_m.copy()
    from pose2robot.twins.human.joints import HumanJoint as J

    p[J.LEFT_ELBOW] = p[J.LEFT_SHOULDER] + [0.3, 0.0, 0.0]
    p[J.LEFT_WRIST] = p[J.LEFT_ELBOW] + [0.25, 0.0, 0.0]
    plain, mirror = map_skeleton(p).q_rad, map_skeleton(p, MappingConfig(mirror=True)).q_rad
    rest = map_skeleton(HumanTwin.default().rest_positions_m).q_rad
    assert wrapped_diff(plain[arm_slice("right")], rest[arm_slice("right")]).max() < 1e-9
    assert wrapped_diff(mirror[arm_slice("left")], rest[arm_slice("left")]).max() < 1e-9
    assert wrapped_diff(plain[arm_slice("left")], rest[arm_slice("left")]).max() > 0.5


def test_deterministic_and_stateless() -> None:
    poses = _poses(5, "person", 12) + _poses(5, "wild", 3) + _poses(2, "person", 1, reachable=False)
    first = [map_skeleton(p).q_rad.copy() for p in poses]
    for p, q in zip(reversed(poses), reversed(first), strict=True):  # other order, caches warm
        assert np.array_equal(map_skeleton(p).q_rad, q)
        assert np.array_equal(map_skeleton(p.copy()).q_rad, q)


def _check_output(p: np.ndarray, mirror: bool) -> None:
    r = map_skeleton(p, MappingConfig(mirror=mirror))
    assert r.q_rad.shape == (14,)
    assert np.all(np.isfinite(r.q_rad))
    assert np.all(r.q_rad >= LOWER_RAD) and np.all(r.q_rad <= UPPER_RAD)
    out = r.to_json()
    assert out["limits_ok"] is True
    json.dumps(out, allow_nan=False)  # no NaN / inf anywhere in the result
    assert set(r.saturated) <= set(URDF_JOINT_NAMES)


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_outputs_within_abb_limits_and_finite_reachable(seed: int, mirror: bool) -> None:
    for kind in KINDS:
        for p in _poses(700 + seed, kind, 40):
            _check_output(p, mirror)


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("kind", ["wild", "wide"])
def test_outputs_within_abb_limits_and_finite_unreachable(kind: str, mirror: bool) -> None:
    """Random joint clouds and very wide poses (mostly unreachable: the slow path, so few of them)."""
    rng = np.random.default_rng(800 + mirror)
    for _ in range(3):
        _check_output(wild(rng) if kind == "wild" else person_like(rng, spread=1.5), mirror)


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("seed", range(3))
def test_reachable_pose_robot_axes_point_along_the_arms(seed: int, kind: str) -> None:
    model = YumiModel.default()
    for p in _poses(400 + seed, kind, 20, reachable=True):
        r = map_skeleton(p)
        twin_arms = chest_arms(r.twin)
        for side in SIDES:
            frames = model.arm_frames(side, r.q_rad[arm_slice(side)])
            upper_axis, fore_axis = frames[2, :3, 2], frames[4, :3, 2]
            upper, fore = arm_directions_in_chest(p, side)  # the skeleton itself, our own chest frame
            assert angle(upper_axis, upper) < 1e-6 and angle(fore_axis, fore) < 1e-6
            a = twin_arms[side]  # and the human twin's arm in its chest frame
            assert angle(upper_axis, a[1] - a[0]) < 1e-6 and angle(fore_axis, a[2] - a[1]) < 1e-6
        assert r.accuracy.mean_pct > 100 - 1e-6


def test_saturated_pose_reports_the_clipped_joints_at_their_limits() -> None:
    """docs/mapping.md: the joints left at a limit are listed as saturated (within 1e-6 rad of it)."""
    for p in _poses(9, "person", 2, reachable=False):
        r = map_skeleton(p)
        assert r.saturated
        idx = [URDF_JOINT_NAMES.index(n) for n in r.saturated]
        at_limit = np.minimum(np.abs(r.q_rad[idx] - LOWER_RAD[idx]), np.abs(r.q_rad[idx] - UPPER_RAD[idx]))
        assert np.all(at_limit <= 1e-6)
        others = [i for i in range(14) if i not in idx]
        q = r.q_rad[others]
        assert np.all(np.minimum(np.abs(q - LOWER_RAD[others]), np.abs(q - UPPER_RAD[others])) > 1e-6)


# Former defect, fixed (the test below guards it): theorem._unit refuses vectors shorter than an absolute 1e-12 and
# vector norms overflow beyond ~1e154, so a skeleton that passes validation (relative checks) at scale <= 1e-12 or
# >= 1e200 crashes with a bare ValueError (CLI: traceback) instead of mapping or a clear error


@pytest.mark.parametrize("scale", [1e-13, 1e-150, 1e200])
def test_extreme_scales_map_or_fail_cleanly(scale: float) -> None:
    p = person_like(np.random.default_rng(1))
    expected = map_skeleton(p).q_rad
    try:
        q = map_skeleton(p * scale).q_rad
    except InvalidSkeleton:
        return
    assert wrapped_diff(q, expected).max() < INVARIANCE_TOL_RAD
