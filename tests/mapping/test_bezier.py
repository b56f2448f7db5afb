"""Bezier curves of an arm (paper 001, Eq. 19): Bernstein basis, equidistant control points, split points."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

from pose2robot.mapping.accuracy import arm_accuracy
from pose2robot.mapping.bezier import (
    DEGREE,
    SPLIT_BERNSTEIN,
    SPLIT_U,
    arm_samples,
    bernstein_matrix,
    equidistant_control_points,
    evaluate,
)


def _de_casteljau(cp: np.ndarray, u: float) -> np.ndarray:
    """Reference evaluation of a Bezier curve (repeated linear interpolation, no Bernstein basis)."""
    pts = np.array(cp, dtype=float)
    while len(pts) > 1:
        pts = (1.0 - u) * pts[:-1] + u * pts[1:]
    return pts[0]


def _random_arm(rng: np.random.Generator) -> np.ndarray:
    return rng.normal(size=(3, 3)) * rng.uniform(0.1, 2.0)


@pytest.mark.parametrize("degree", [1, 2, 3, 6, 9])
def test_bernstein_partition_of_unity_and_definition(degree: int) -> None:
    u = np.concatenate([[0.0, 1.0], np.random.default_rng(degree).uniform(0, 1, 200)])
    b = bernstein_matrix(u, degree)
    assert b.shape == (len(u), degree + 1)
    assert np.all(b >= 0)
    assert np.allclose(b.sum(axis=1), 1.0, atol=1e-14)
    for k in (0, 5, 100):
        expected = [comb(degree, i) * u[k] ** i * (1 - u[k]) ** (degree - i) for i in range(degree + 1)]
        assert np.allclose(b[k], expected, atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_curve_endpoints_and_de_casteljau(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cp = rng.normal(size=(DEGREE + 1, 3))
    ends = evaluate(cp, np.array([0.0, 1.0]))
    assert np.allclose(ends[0], cp[0], atol=1e-15) and np.allclose(ends[1], cp[6], atol=1e-15)
    u = rng.uniform(0, 1, 25)
    assert np.allclose(evaluate(cp, u), [_de_casteljau(cp, x) for x in u], atol=1e-12)


def test_split_parameters_are_k_over_6() -> None:
    assert DEGREE == 6
    assert np.allclose(SPLIT_U, [k / 6 for k in range(7)])
    assert np.allclose(SPLIT_BERNSTEIN, bernstein_matrix(np.arange(7) / 6.0))


def _arc_length_positions(polyline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Arc-length coordinate of each point along the polyline; asserts each point lies on it."""
    out = []
    for p in points:
        s_here = None
        start = 0.0
        for a, b in zip(polyline[:-1], polyline[1:], strict=True):
            ab = b - a
            t = np.clip((p - a) @ ab / (ab @ ab), 0, 1)
            if np.linalg.norm(a + t * ab - p) < 1e-12:
                s_here = start + t * np.linalg.norm(ab)
                break
            start += np.linalg.norm(ab)
        assert s_here is not None, f"{p} is not on the polyline"
        out.append(s_here)
    return np.array(out)


@pytest.mark.parametrize("seed", range(5))
def test_seven_equidistant_control_points_on_shoulder_elbow_wrist(seed: int) -> None:
    rng = np.random.default_rng(seed)
    arm = _random_arm(rng)
    cp = equidistant_control_points(arm)
    assert cp.shape == (7, 3)
    assert np.allclose(cp[0], arm[0]) and np.allclose(cp[6], arm[2])
    s = _arc_length_positions(arm, cp)
    total = np.linalg.norm(arm[1] - arm[0]) + np.linalg.norm(arm[2] - arm[1])
    assert np.allclose(np.diff(s), total / 6.0, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_arm_samples_are_the_curve_at_k_over_6(seed: int) -> None:
    rng = np.random.default_rng(seed)
    arm = _random_arm(rng)
    samples = arm_samples(*arm)
    cp = equidistant_control_points(arm)
    assert np.allclose(samples, [_de_casteljau(cp, k / 6) for k in range(7)], atol=1e-12)
    assert np.allclose(samples[0], arm[0]) and np.allclose(samples[6], arm[2])


def test_straight_arm_curve_is_the_arm_itself() -> None:
    """Collinear equidistant control points: C(u) runs uniformly along the line (sum i/6 B_6,i(u) = u)."""
    arm = np.array([[0.0, 0, 0], [0.0, 0, -0.3], [0.0, 0, -0.55]])
    assert np.allclose(arm_samples(*arm), [[0.0, 0, -0.55 * k / 6] for k in range(7)], atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_bezier_similarity_of_an_arm_with_itself_is_100(seed: int) -> None:
    arm = _random_arm(np.random.default_rng(seed))
    acc = arm_accuracy(arm, arm)
    assert acc.accuracy_pct == 100.0 and acc.error_pct == 0.0
    assert acc.mean_position_error_mm == 0.0
