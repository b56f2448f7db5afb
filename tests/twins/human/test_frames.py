"""The torso frames: orthonormal, right-handed, move with the skeleton, the stated axes, equal to the twin's
own root and spine frames; align_to_twin: own body frame, root at the origin, the twin's size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.frames import (
    align_to_twin,
    body_frame,
    chest_frame,
    facing_axes,
    to_body_frame,
    total_segment_length,
)
from pose2robot.twins.human.joints import HumanJoint
from pose2robot.twins.human.model import N_JOINTS, HumanTwin
from pose2robot.twins.human.skeleton import read_skeleton_file

J = HumanJoint
CMU = Path(__file__).resolve().parents[2] / "data" / "mocap_skeletons_cmu.jsonl"
FRAMES = {"body": body_frame, "chest": chest_frame}


@pytest.fixture(scope="module")
def cmu() -> np.ndarray:
    """(100, 15, 3) real poses (CMU motion capture), metres, the mocap's world frame."""
    return np.stack([p for _, p in read_skeleton_file(CMU)])


def twin_pose(seed: int, amplitude_rad: float = 0.6) -> np.ndarray:
    """A (15, 3) pose of the twin (random joint rotations, random root orientation)."""
    rng = np.random.default_rng(seed)
    r_local = Rotation.from_rotvec(rng.normal(0.0, amplitude_rad / 2, (N_JOINTS, 3))).as_matrix()
    r_local[0] = Rotation.random(random_state=seed).as_matrix()
    return HumanTwin.default().forward_kinematics(r_local)[0]


def moved(p: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The same skeleton(s) in another rigid frame and at another scale, and the rotation used."""
    rng = np.random.default_rng(seed + 1000)
    rot = Rotation.random(random_state=seed).as_matrix()
    return rng.uniform(0.01, 100.0) * p @ rot.T + rng.normal(0, 2, 3), rot


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("name", FRAMES)
def test_orthonormal_and_right_handed(cmu: np.ndarray, name: str) -> None:
    r = FRAMES[name](cmu)
    assert r.shape == (len(cmu), 3, 3)
    np.testing.assert_allclose(np.swapaxes(r, 1, 2) @ r, np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(r[..., 0], r[..., 1]), r[..., 2], atol=1e-12)  # x × y = z


@pytest.mark.parametrize("name", FRAMES)
def test_batch_equals_one_by_one(cmu: np.ndarray, name: str) -> None:
    np.testing.assert_array_equal(FRAMES[name](cmu), np.stack([FRAMES[name](p) for p in cmu]))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("name", FRAMES)
def test_frames_move_with_the_skeleton(cmu: np.ndarray, name: str, seed: int) -> None:
    """p' = s p R^T + t turns every frame by R: R_F'_frame = R R_F_frame (translation and scale drop out)."""
    p2, rot = moved(cmu, seed)
    np.testing.assert_allclose(FRAMES[name](p2), rot @ FRAMES[name](cmu), atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_body_frame_coordinates_are_invariant(cmu: np.ndarray, seed: int) -> None:
    p2, _ = moved(cmu, seed)
    scale = np.linalg.norm(p2[:, J.NECK] - p2[:, J.PELVIS], axis=-1) / np.linalg.norm(
        cmu[:, J.NECK] - cmu[:, J.PELVIS], axis=-1
    )
    np.testing.assert_allclose(to_body_frame(p2), scale[:, None, None] * to_body_frame(cmu), atol=1e-9 * scale[0])


def test_body_axes_as_stated(cmu: np.ndarray) -> None:
    """y exactly along the hip line (to the left hip), the spine in the y-z plane pointing up, x forward."""
    b = to_body_frame(cmu)
    hips = b[:, J.LEFT_HIP] - b[:, J.RIGHT_HIP]
    np.testing.assert_allclose(_unit(hips), np.broadcast_to([0.0, 1.0, 0.0], hips.shape), atol=1e-12)
    spine = b[:, J.NECK]
    np.testing.assert_allclose(spine[:, 0], 0.0, atol=1e-12)
    assert np.all(spine[:, 2] > 0)
    np.testing.assert_allclose(b[:, J.PELVIS], 0.0)
    r = body_frame(cmu)
    forward = np.cross(cmu[:, J.LEFT_HIP] - cmu[:, J.RIGHT_HIP], cmu[:, J.NECK] - cmu[:, J.PELVIS])
    np.testing.assert_allclose(r[..., 0], _unit(forward), atol=1e-12)  # x = left × up


def test_chest_axes_as_stated(cmu: np.ndarray) -> None:
    """z exactly along the spine, the shoulder line in the y-z plane pointing left, x = y × z forward."""
    r = chest_frame(cmu)
    np.testing.assert_allclose(r[..., 2], _unit(cmu[:, J.NECK] - cmu[:, J.PELVIS]), atol=1e-12)
    shoulders = np.einsum("nij,ni->nj", r, cmu[:, J.LEFT_SHOULDER] - cmu[:, J.RIGHT_SHOULDER])
    np.testing.assert_allclose(shoulders[:, 0], 0.0, atol=1e-12)
    assert np.all(shoulders[:, 1] > 0)


def test_rest_twin_frames_are_the_identity() -> None:
    rest = HumanTwin.default().rest_positions_m
    np.testing.assert_allclose(body_frame(rest), np.eye(3), atol=1e-15)
    np.testing.assert_allclose(chest_frame(rest), np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.stack(facing_axes(rest), axis=1), np.eye(3), atol=1e-15)


def test_a_person_facing_the_camera_has_forward_towards_it() -> None:
    """Facing an OpenCV camera (x right, y down, z away): body x -> -z_cam, y (left) -> +x_cam, z -> -y_cam."""
    r_cam_body = np.array([[0, 1, 0], [0, 0, -1], [-1, 0, 0]], dtype=float)
    cam = HumanTwin.default().rest_positions_m @ r_cam_body.T + [0.0, 0.2, 3.0]
    np.testing.assert_allclose(body_frame(cam), r_cam_body, atol=1e-15)


def test_frames_are_the_twins_root_and_spine_frames(cmu: np.ndarray) -> None:
    """One body frame: the twin corrected to a skeleton has exactly the skeleton's body and chest frames."""
    for p in cmu:
        pose = correct_twin(p)
        np.testing.assert_allclose(pose.g[J.PELVIS], body_frame(p), atol=1e-12)
        np.testing.assert_allclose(pose.g[J.NECK], chest_frame(p), atol=1e-12)


def test_facing_axes_follow_the_torso(cmu: np.ndarray) -> None:
    """The renderer's facing is no body frame, but lies near it on real poses (6° median, 32° max apart)."""
    for p in cmu[:20]:
        fwd, left, up = facing_axes(p)
        np.testing.assert_allclose(np.cross(fwd, left), up, atol=1e-12)
        assert fwd @ body_frame(p)[:, 0] > np.cos(np.radians(35.0))


@pytest.mark.parametrize(
    "joint, onto, message",
    [
        (J.LEFT_HIP, J.RIGHT_HIP, "coincide"),
        (J.NECK, J.PELVIS, "coincide"),
        (J.LEFT_SHOULDER, J.RIGHT_SHOULDER, "coincide"),
    ],
)
def test_degenerate_torso_is_a_clear_error(joint: J, onto: J, message: str) -> None:
    p = HumanTwin.default().rest_positions_m.copy()
    p[joint] = p[onto]
    frames = (body_frame, to_body_frame) if joint != J.LEFT_SHOULDER else (chest_frame,)
    for frame in frames:
        with pytest.raises(InvalidSkeleton, match=message):
            frame(p)


def test_lines_parallel_to_the_spine_are_a_clear_error() -> None:
    p = HumanTwin.default().rest_positions_m.copy()
    p[J.LEFT_HIP], p[J.RIGHT_HIP] = [0.0, 0.0, 0.1], [0.0, 0.0, -0.1]
    with pytest.raises(InvalidSkeleton, match="hip line is parallel to the spine"):
        body_frame(p)
    p = HumanTwin.default().rest_positions_m.copy()
    p[J.LEFT_SHOULDER], p[J.RIGHT_SHOULDER] = [0.0, 0.0, 0.6], [0.0, 0.0, 0.4]
    with pytest.raises(InvalidSkeleton, match="shoulder line is parallel to the spine"):
        chest_frame(p)


def test_wrong_shape_is_a_clear_error() -> None:
    with pytest.raises(InvalidSkeleton, match=r"\(\.\.\., 15, 3\)"):
        body_frame(np.zeros((14, 3)))


# --- align_to_twin --------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_aligned_skeleton_is_invariant_to_frame_and_scale(seed: int) -> None:
    p = twin_pose(seed)
    np.testing.assert_allclose(align_to_twin(moved(p, seed)[0]), align_to_twin(p), atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_aligned_skeleton_root_axes_and_size(seed: int) -> None:
    a = align_to_twin(moved(twin_pose(seed), seed)[0])
    np.testing.assert_allclose(a[J.PELVIS], 0.0, atol=1e-12)
    assert total_segment_length(a) == pytest.approx(HumanTwin.default().segment_lengths_m.sum())
    np.testing.assert_allclose(_unit(a[J.LEFT_HIP] - a[J.RIGHT_HIP]), [0, 1, 0], atol=1e-9)
    assert abs(a[J.NECK][0]) < 1e-9 and a[J.NECK][2] > 0


def test_rest_twin_aligns_to_itself() -> None:
    rest = HumanTwin.default().rest_positions_m
    np.testing.assert_allclose(align_to_twin(rest), rest - rest[J.PELVIS], atol=1e-12)


def test_align_rejects_a_bad_skeleton() -> None:
    p = twin_pose(0)
    p[3] = np.nan
    with pytest.raises(InvalidSkeleton):
        align_to_twin(p)
