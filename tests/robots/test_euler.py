"""Euler split (paper 000 Eq. 1) and the elbow rule (Eq. 7), against scipy and hand-computed angles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.mapping.euler import elbow_omega, euler_from_matrix, euler_solutions, matrix_from_euler

ORDERS = ("ZYX", "XYZ", "ZXY", "YZX", "XZY", "YXZ")


@pytest.mark.parametrize("order", ORDERS)
def test_matches_scipy_intrinsic_and_both_solutions_reconstruct(order: str) -> None:
    rng = np.random.default_rng(3)
    for R in Rotation.random(50, random_state=rng).as_matrix():
        ours = euler_from_matrix(R, order)
        np.testing.assert_allclose(ours, Rotation.from_matrix(R).as_euler(order), atol=1e-9)
        for sol in euler_solutions(R, order):
            np.testing.assert_allclose(matrix_from_euler(sol, order), R, atol=1e-9)


def test_paper_zyx_hand_computed() -> None:
    phi, theta, psi = math.radians(30), math.radians(-20), math.radians(45)
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    Rz = np.array([[cf, -sf, 0], [sf, cf, 0], [0, 0, 1]])  # Eq. 1, written out
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    Rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    np.testing.assert_allclose(euler_from_matrix(Rz @ Ry @ Rx, "ZYX"), (phi, theta, psi), atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_gimbal_lock_reconstructs(order: str) -> None:
    R = matrix_from_euler((0.4, math.pi / 2, -0.3), order)
    a, b, c = euler_from_matrix(R, order)
    assert b == pytest.approx(math.pi / 2) and c == 0.0
    np.testing.assert_allclose(matrix_from_euler((a, b, c), order), R, atol=1e-9)


def test_elbow_omega_hand_computed() -> None:
    # Eq. 7 with x along the forearm: phi = 30°, theta = 40° -> cos φ cos θ = 0.66341, Ω = 180° − 48.44° = 131.56°
    R = matrix_from_euler((math.radians(30), math.radians(40), math.radians(70)), "ZYX")
    assert math.degrees(elbow_omega(R)) == pytest.approx(131.56, abs=0.01)
    assert elbow_omega(np.eye(3)) == pytest.approx(math.pi)  # straight arm
    assert elbow_omega(matrix_from_euler((0, 0, 1.2), "ZYX")) == pytest.approx(math.pi)  # pure twist: no bend
    # forearm along -z (the twin's rest direction), bent 50° about -y (flexion): Ω = 130°
    bend = Rotation.from_rotvec([0, -math.radians(50), 0]).as_matrix()
    assert math.degrees(elbow_omega(bend, np.array([0, 0, -1.0]))) == pytest.approx(130.0)
    # the same bend expressed with the link axis given: equals the angle between the link directions
    R = Rotation.random(random_state=5).as_matrix()
    d = np.array([0, 0, -1.0])
    assert elbow_omega(R, d) == pytest.approx(math.pi - math.acos(d @ R @ d))


def test_bad_order() -> None:
    with pytest.raises(ValueError, match="three distinct axes"):
        euler_from_matrix(np.eye(3), "ZZX")
