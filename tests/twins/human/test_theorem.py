"""The plane/line rotation theorem (paper 001, §3.2, Eqs. 10–17) checked against its definition.

Every rotation the theorem module returns must be a proper rotation (orthonormal, det +1), map the line
onto the line and the plane normal onto the plane normal, and the closed form must equal the literal
two-step construction (plane rotation, then line rotation). The printed Eqs. 16–17 (with R_B read as R_A)
are rebuilt here verbatim to document that they are not a rotation matrix.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.twins.human.theorem import (
    frame_from_line_and_plane,
    line_rotation,
    plane_line_rotation,
    plane_line_rotation_two_step,
    rodrigues,
)

ORTHO_TOL = 1e-9
DIR_TOL_RAD = 1e-9
SEEDS = range(6)

# Former defects, fixed; the near-antiparallel, seed-5 and two-step-pi tests below guard against them:
# - line_rotation treats every pair within ~4.5e-5 rad of antiparallel (a.b < -1 + 1e-9) as exactly antiparallel and
#   returns a pi rotation, so a lands up to 4.5e-5 rad away from b; just outside that band the 1/(1 + cos) term
#   loses ~1e-8 of orthogonality
# - line_rotation loses orthogonality near antiparallel inputs (c I + [v]x + v v^T / (1 + c) divides by 1 + c ~
#   1e-8): in this seeded draw step 2 of the two-step construction turns the line by ~pi - 3e-4 rad and returns a
#   matrix with |R^T R - I| = 1.4e-9
# - plane_line_rotation_two_step: when the planes already coincide and the line must turn by pi inside the plane,
#   the line rotation (Eq. 10 undefined) picks an arbitrary perpendicular axis instead of the shared normal, so the
#   plane is flipped; the closed form is right, the two results differ by up to ~2


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors (rad), accurate near 0 and near pi (atan2 form)."""
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))


def _assert_proper_rotation(r: np.ndarray) -> None:
    assert r.shape == (3, 3)
    assert np.all(np.isfinite(r))
    assert np.abs(r.T @ r - np.eye(3)).max() < ORTHO_TOL
    assert abs(np.linalg.det(r) - 1.0) < ORTHO_TOL


def _random_pairs(seed: int, n: int = 50) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random direction pairs at every scale, incl. nearly parallel and nearly antiparallel ones."""
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(n):
        a = rng.normal(size=3) * 10 ** rng.uniform(-3, 3)
        b = rng.normal(size=3) * 10 ** rng.uniform(-3, 3)
        pairs.append((a, b))
    for eps in (1e-2, 1e-4, 1e-7, 0.0):  # a and b (anti)parallel up to eps rad
        a = _unit(rng.normal(size=3))
        perp = _unit(np.cross(a, rng.normal(size=3)))
        pairs.append((a, Rotation.from_rotvec(eps * perp).apply(a) * 3.0))
        pairs.append((a, Rotation.from_rotvec((np.pi - eps) * perp).apply(a) * 0.5))
    return pairs


# ---- line rotation (Eqs. 10-11) ---------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_line_rotation_proper_and_maps_line_onto_line_generic(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3) * 7.0
        r = line_rotation(a, b)
        _assert_proper_rotation(r)
        assert _angle(r @ a, b) < DIR_TOL_RAD
        # smallest rotation: the axis is a x b, so a x b is left unchanged and the angle is Eq. 11
        axis = np.cross(a, b)
        assert np.allclose(r @ axis, axis, atol=1e-12 * np.linalg.norm(axis))
        rotvec = Rotation.from_matrix(r).as_rotvec()
        assert np.linalg.norm(rotvec) == pytest.approx(_angle(a, b), abs=1e-9)


@pytest.mark.parametrize("eps", [0.0, 1e-9, 1e-7, 1e-6, 1e-5, 3e-5, 1e-4, 1e-3])
def test_line_rotation_parallel_inputs(eps: float) -> None:
    a = _unit(np.array([0.3, -0.2, 0.9]))
    b = Rotation.from_rotvec(eps * _unit(np.cross(a, [1.0, 0, 0]))).apply(a)
    r = line_rotation(a, b)
    _assert_proper_rotation(r)
    assert _angle(r @ a, b) < DIR_TOL_RAD


@pytest.mark.parametrize("eps", [0.0, 1e-2, 1e-3])
def test_line_rotation_antiparallel_inputs(eps: float) -> None:
    a = _unit(np.array([0.3, -0.2, 0.9]))
    b = Rotation.from_rotvec((np.pi - eps) * _unit(np.cross(a, [1.0, 0, 0]))).apply(a)
    r = line_rotation(a, b)
    _assert_proper_rotation(r)
    assert _angle(r @ a, b) < DIR_TOL_RAD


@pytest.mark.parametrize("eps", [1e-7, 1e-6, 1e-5, 3e-5, 1e-4])
def test_line_rotation_nearly_antiparallel_inputs(eps: float) -> None:
    a = _unit(np.array([0.3, -0.2, 0.9]))
    b = Rotation.from_rotvec((np.pi - eps) * _unit(np.cross(a, [1.0, 0, 0]))).apply(a)
    r = line_rotation(a, b)
    _assert_proper_rotation(r)
    assert _angle(r @ a, b) < DIR_TOL_RAD


def test_line_rotation_rejects_zero_vectors() -> None:
    with pytest.raises(ValueError, match="cannot normalise"):
        line_rotation(np.zeros(3), np.ones(3))


# ---- Rodrigues vs the printed Eqs. 16-17 --------------------------------------------------------------


def _printed_eq16_17(axis: np.ndarray, theta: float) -> np.ndarray:
    """R_plain exactly as printed in Eqs. 16-17, reading the undefined R_B as R_A."""
    x, y, z = axis
    c, s = np.cos(theta), np.sin(theta)
    col1 = [c + x * x * (1 - c), y * x * (1 - c) - z * s, z * x * (1 - c) - y * s]
    col2 = [x * y * (1 - c) - z * s, c + y * y * (1 - c), z * y * (1 - c) - x * s]
    col3 = [x * z * (1 - c) + y * s, y * z * (1 - c) - x * s, c + z * z * (1 - c)]
    return np.column_stack([col1, col2, col3])


@pytest.mark.parametrize("seed", SEEDS)
def test_printed_eq16_17_is_not_orthogonal_but_rodrigues_is(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(20):
        axis = _unit(rng.normal(size=3))
        theta = rng.uniform(0.1, np.pi - 0.1)
        printed = _printed_eq16_17(axis, theta)
        assert np.abs(printed.T @ printed - np.eye(3)).max() > 1e-2  # the typo: not a rotation
        r = rodrigues(axis, theta)
        _assert_proper_rotation(r)
        assert np.allclose(r, Rotation.from_rotvec(theta * axis).as_matrix(), atol=1e-12)
        # fixing the two sign errors the module docstring names turns the printed matrix into Rodrigues
        fixed = printed.copy()
        x, y, z = axis
        fixed[1, 0] = y * x * (1 - np.cos(theta)) + z * np.sin(theta)
        fixed[2, 1] = z * y * (1 - np.cos(theta)) + x * np.sin(theta)
        assert np.allclose(fixed, r, atol=1e-12)


# ---- the theorem: plane + line ------------------------------------------------------------------------


def _random_planes(seed: int, n: int = 60):
    """(line_from, in_plane_from, line_to, in_plane_to) with random scales and random relative pose."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield tuple(rng.normal(size=3) * 10 ** rng.uniform(-2, 2) for _ in range(4))


def _normal(line: np.ndarray, in_plane: np.ndarray) -> np.ndarray:
    return _unit(np.cross(line, in_plane))


@pytest.mark.parametrize("seed", SEEDS)
def test_plane_line_rotation_maps_line_and_normal(seed: int) -> None:
    for lf, pf, lt, pt in _random_planes(seed):
        r = plane_line_rotation(lf, pf, lt, pt)
        _assert_proper_rotation(r)
        assert _angle(r @ lf, lt) < DIR_TOL_RAD
        assert _angle(r @ _normal(lf, pf), _normal(lt, pt)) < DIR_TOL_RAD
        # the rotated in-plane vector lies in the target plane, on the same side of the line
        moved = r @ pf
        assert abs(moved @ _normal(lt, pt)) < 1e-9 * np.linalg.norm(pf)
        assert np.cross(lt, moved) @ np.cross(lt, pt) > 0


_SEED_5 = pytest.param(5)


@pytest.mark.parametrize("seed", [*range(5), _SEED_5])
def test_closed_form_equals_two_step_construction(seed: int) -> None:
    for lf, pf, lt, pt in _random_planes(seed):
        closed = plane_line_rotation(lf, pf, lt, pt)
        two_step = plane_line_rotation_two_step(lf, pf, lt, pt)
        _assert_proper_rotation(two_step)
        assert np.abs(closed - two_step).max() < 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_theorem_recovers_a_rigid_rotation(seed: int) -> None:
    """Target plane = a rotated copy of the source plane: the theorem gives back that rotation."""
    rng = np.random.default_rng(seed)
    for rot in Rotation.random(30, random_state=rng):
        lf, pf = rng.normal(size=3), rng.normal(size=3)
        truth = rot.as_matrix()
        assert np.abs(plane_line_rotation(lf, pf, truth @ lf, 3.0 * truth @ pf) - truth).max() < 1e-9
        assert np.abs(plane_line_rotation_two_step(lf, pf, truth @ lf, truth @ pf) - truth).max() < 1e-9


def test_two_step_when_planes_antiparallel() -> None:
    """Normals opposite (plane rotation by pi): the construction must still be well defined."""
    lf, pf = np.array([1.0, 0.2, 0.0]), np.array([0.0, 1.0, 0.3])
    truth = Rotation.from_rotvec(np.pi * _unit(lf)).as_matrix()  # flips the normal, keeps the line
    for f in (plane_line_rotation, plane_line_rotation_two_step):
        assert np.abs(f(lf, pf, truth @ lf, truth @ pf) - truth).max() < 1e-9


def test_two_step_when_line_turns_by_pi_inside_the_plane() -> None:
    rng = np.random.default_rng(0)
    lf, pf = rng.normal(size=3), rng.normal(size=3)
    truth = Rotation.from_rotvec(np.pi * _normal(lf, pf)).as_matrix()
    closed = plane_line_rotation(lf, pf, truth @ lf, truth @ pf)
    assert np.abs(closed - truth).max() < 1e-9
    assert np.abs(plane_line_rotation_two_step(lf, pf, truth @ lf, truth @ pf) - truth).max() < 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_frame_from_line_and_plane_is_right_handed(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(30):
        line, in_plane = rng.normal(size=3), rng.normal(size=3)
        f = frame_from_line_and_plane(line, in_plane)
        _assert_proper_rotation(f)
        assert _angle(f[:, 0], line) < DIR_TOL_RAD
        assert abs(f[:, 2] @ in_plane) < 1e-12 * np.linalg.norm(in_plane)
        assert f[:, 1] @ in_plane > 0
