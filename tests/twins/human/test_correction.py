"""Correcting the human twin to a target skeleton (plane/line theorem, paper 001 §3.2).

From a target in any rigid frame and at any scale, every twin segment must point where the target's does
(≤ 1e-6 rad) while the twin keeps its own segment lengths (≤ 1e-12 m); the torso (pelvis) and chest frames
come from the skeleton itself. Targets here are built independently: the twin's FK with random rotations
and random per-segment stretching ("other people"), and wild random joint clouds.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.anthropometry import Anthropometry
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import PARENT_INDEX, HumanJoint
from pose2robot.twins.human.model import HumanTwin

J = HumanJoint
DIR_TOL_RAD = 1e-6
LEN_TOL_M = 1e-12
PARENTS = np.array(PARENT_INDEX[1:])
CHILDREN = np.arange(1, 15)


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise angle (rad) between (n, 3) arrays, atan2 form (exact near 0)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))


def _segments(p: np.ndarray) -> np.ndarray:
    return p[CHILDREN] - p[PARENTS]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def person_like(rng: np.random.Generator, spread: float = 0.7) -> np.ndarray:
    """A skeleton from the twin's FK with random local rotations and each segment stretched by 0.6-1.5."""
    twin = HumanTwin.default()
    r = Rotation.from_rotvec(rng.normal(size=(15, 3)) * spread).as_matrix()
    p, _ = twin.forward_kinematics(r)
    out = np.zeros_like(p)
    stretch = rng.uniform(0.6, 1.5, size=15)
    for j in range(1, 15):
        out[j] = out[PARENT_INDEX[j]] + stretch[j] * (p[j] - p[PARENT_INDEX[j]])
    return out


def wild(rng: np.random.Generator) -> np.ndarray:
    return rng.normal(size=(15, 3))


def rigid(rng: np.random.Generator, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """p moved by a random rotation, scale 0.01-100 and translation: (moved, R, s, t)."""
    rot = Rotation.random(random_state=rng).as_matrix()
    s = 10 ** rng.uniform(-2, 2)
    t = rng.normal(size=3) * 10 * s
    return s * p @ rot.T + t, rot, s, t


TARGETS = [("person", person_like), ("wild", wild)]


@pytest.mark.parametrize(("kind", "make"), TARGETS)
@pytest.mark.parametrize("seed", range(4))
def test_segments_point_along_target_and_keep_twin_lengths(kind, make, seed: int) -> None:
    rng = np.random.default_rng(seed)
    twin = HumanTwin(Anthropometry(rng.uniform(1.4, 2.0)))
    for _ in range(40):
        target, _, _, _ = rigid(rng, make(rng))
        pose = correct_twin(target, twin)
        assert np.all(np.isfinite(pose.p_m)) and np.all(np.isfinite(pose.r_local))
        assert _angles(_segments(pose.p_m), _segments(target)).max() < DIR_TOL_RAD
        lengths = np.linalg.norm(_segments(pose.p_m), axis=1)
        assert np.abs(lengths - twin.segment_lengths_m[1:]).max() < LEN_TOL_M
        assert np.allclose(pose.p_m[J.PELVIS], target[J.PELVIS])


@pytest.mark.parametrize("seed", range(4))
def test_local_rotations_are_proper_and_quaternions_unit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(20):
        pose = correct_twin(rigid(rng, person_like(rng))[0])
        r = pose.r_local
        assert np.abs(np.einsum("nji,njk->nik", r, r) - np.eye(3)).max() < 1e-12
        assert np.allclose(np.linalg.det(r), 1.0)
        assert np.allclose(np.linalg.norm(pose.quaternions_wxyz(), axis=1), 1.0)


@pytest.mark.parametrize("seed", range(4))
def test_rest_pose_in_any_frame_gives_identity_joints(seed: int) -> None:
    """A moved and scaled copy of the twin's rest pose: root rotation = that motion, every joint identity."""
    rng = np.random.default_rng(seed)
    twin = HumanTwin.default()
    target, rot, _, t = rigid(rng, twin.rest_positions_m)
    pose = correct_twin(target, twin)
    assert np.allclose(pose.r_local[J.PELVIS], rot, atol=1e-12)
    assert np.allclose(pose.r_local[1:], np.eye(3), atol=1e-12)
    assert np.allclose(pose.positions_in_body_frame(), twin.rest_positions_m, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_twins_own_poses_round_trip(seed: int) -> None:
    """Target = the twin itself in a pose its hinges allow: correction reproduces every joint position."""
    rng = np.random.default_rng(seed)
    twin = HumanTwin.default()
    for _ in range(20):
        r = Rotation.from_rotvec(rng.normal(size=(15, 3))).as_matrix()
        for wrist, knee_child in ((J.LEFT_WRIST, J.LEFT_ANKLE), (J.RIGHT_WRIST, J.RIGHT_ANKLE)):
            r[wrist] = Rotation.from_rotvec([0, -rng.uniform(0.1, 2.5), 0]).as_matrix()  # elbow flexion
            r[knee_child] = Rotation.from_rotvec([0, rng.uniform(0.1, 2.3), 0]).as_matrix()  # knee flexion
        target, _ = twin.forward_kinematics(r, rng.normal(size=3))
        pose = correct_twin(target, twin)
        assert np.abs(pose.p_m - target).max() < 1e-9


def _frame_from(line: np.ndarray, in_plane: np.ndarray) -> np.ndarray:
    """Columns (x, y, z) of a frame with z along ``line`` and y in the plane of ``line`` and ``in_plane``."""
    z = _unit(line)
    y = _unit(in_plane - (in_plane @ z) * z)
    return np.column_stack([np.cross(y, z), y, z])


@pytest.mark.parametrize(("kind", "make"), TARGETS)
def test_torso_and_chest_frames_come_from_the_skeleton(kind, make) -> None:
    """Pelvis frame: y along the hip line (right -> left hip), z in the plane of hip line and spine, x
    forward. Chest (spine segment) frame: z along the spine, y in the plane of spine and shoulder line."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        p = rigid(rng, make(rng))[0]
        pose = correct_twin(p)
        hip_line = p[J.LEFT_HIP] - p[J.RIGHT_HIP]
        spine = p[J.NECK] - p[J.PELVIS]
        y = _unit(hip_line)
        z = _unit(spine - (spine @ y) * y)
        pelvis = np.column_stack([np.cross(y, z), y, z])
        assert np.abs(pose.g[J.PELVIS] - pelvis).max() < 1e-9
        chest = _frame_from(spine, p[J.LEFT_SHOULDER] - p[J.RIGHT_SHOULDER])
        assert np.abs(pose.g[J.NECK] - chest).max() < 1e-9


@pytest.mark.parametrize("seed", range(3))
def test_moving_the_target_moves_only_the_root(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(20):
        p = person_like(rng)
        moved, rot, _, _ = rigid(rng, p)
        a, b = correct_twin(p), correct_twin(moved)
        assert np.allclose(b.r_local[1:], a.r_local[1:], atol=1e-9)
        assert np.allclose(b.g, np.einsum("ij,njk->nik", rot, a.g), atol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_elbows_and_knees_are_hinges(seed: int) -> None:
    """The forearm and shank rotate about the twin's hinge axis (segment-frame y) only."""
    rng = np.random.default_rng(seed)
    y = np.array([0.0, 1.0, 0.0])
    for _ in range(30):
        pose = correct_twin(rigid(rng, person_like(rng, spread=1.2))[0])
        for j in (J.LEFT_WRIST, J.RIGHT_WRIST, J.LEFT_ANKLE, J.RIGHT_ANKLE):
            assert np.allclose(pose.r_local[j] @ y, y, atol=1e-9), j.key


def test_straight_limbs_and_degenerate_planes_stay_finite() -> None:
    """Rest pose (straight arms and legs) with the spine along the hip line and the shoulder line."""
    p = HumanTwin.default().rest_positions_m.copy()
    pose = correct_twin(p)
    assert np.all(np.isfinite(pose.r_local))
    q = p.copy()
    q[J.NECK] = q[J.PELVIS] + np.array([0.0, 0.5, 0.0])  # spine along the hip line and the shoulder line
    q[J.HEAD] = q[J.NECK] + np.array([0.0, 0.0, 0.3])
    pose = correct_twin(q)
    assert np.all(np.isfinite(pose.r_local))
    assert _angles(_segments(pose.p_m), _segments(q)).max() < DIR_TOL_RAD


# Former defect, fixed (the test below guards it): correct_twin inherits line_rotation's antiparallel shortcut: a
# segment pointing within ~4.5e-5 rad of straight back along its parent's (forearm folded onto the upper arm, head
# bent down onto the spine) is placed exactly antiparallel, off the target by up to 4.5e-5 rad


@pytest.mark.parametrize("eps", [1e-5, 3e-5])
@pytest.mark.parametrize("child", [J.LEFT_WRIST, J.HEAD])
def test_segment_folded_almost_back_onto_its_parent(eps: float, child: HumanJoint) -> None:
    p = HumanTwin.default().rest_positions_m.copy()
    parent = PARENT_INDEX[child]
    back = _unit(p[PARENT_INDEX[parent]] - p[parent])
    p[child] = p[parent] + 0.2 * Rotation.from_rotvec([eps, 0.0, 0.0]).apply(back)
    pose = correct_twin(p)
    assert _angles(_segments(pose.p_m), _segments(p)).max() < DIR_TOL_RAD


@pytest.mark.parametrize(
    ("a", "b"), [(J.NECK, J.LEFT_SHOULDER), (J.LEFT_ELBOW, J.LEFT_WRIST), (J.PELVIS, J.RIGHT_HIP), (J.NECK, J.HEAD)]
)
def test_coincident_adjacent_joints_are_refused(a: HumanJoint, b: HumanJoint) -> None:
    p = HumanTwin.default().rest_positions_m.copy()
    p[b] = p[a]
    with pytest.raises(InvalidSkeleton, match=f"{a.key} and {b.key} coincide"):
        correct_twin(p)


# Former defect, fixed (the test below guards it): coincident left/right hips (or shoulders) pass validation (only
# parent-child segments are checked) although the hip and shoulder lines define the torso and chest frames: hips
# give a NaN twin (RuntimeWarning), shoulders a bare ValueError from theorem._unit


@pytest.mark.parametrize(("a", "b"), [(J.LEFT_HIP, J.RIGHT_HIP), (J.LEFT_SHOULDER, J.RIGHT_SHOULDER)])
def test_coincident_left_and_right_torso_joints_are_refused(a: HumanJoint, b: HumanJoint) -> None:
    p = HumanTwin.default().rest_positions_m.copy()
    p[b] = p[a]
    with pytest.raises(InvalidSkeleton, match=f"{a.key}.*{b.key}|{b.key}.*{a.key}"):
        correct_twin(p)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_target_is_refused(bad: float) -> None:
    p = HumanTwin.default().rest_positions_m.copy()
    p[J.RIGHT_KNEE, 1] = bad
    with pytest.raises(InvalidSkeleton, match="right_knee"):
        correct_twin(p)
