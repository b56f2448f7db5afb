"""vecmath: the single-3-vector helpers agree with numpy; ``unit`` refuses vectors without a direction."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.vecmath import cross3, norm3, unit


@pytest.mark.parametrize("seed", range(5))
def test_helpers_match_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6), rng.normal(size=3)
    np.testing.assert_allclose(cross3(a, b), np.cross(a, b), rtol=1e-12, atol=0)
    assert norm3(a) == pytest.approx(float(np.linalg.norm(a)), rel=1e-14)
    np.testing.assert_allclose(unit(a), a / np.linalg.norm(a), rtol=1e-14)
    stack = rng.normal(size=(4, 5, 3))
    np.testing.assert_allclose(unit(stack), stack / np.linalg.norm(stack, axis=-1, keepdims=True), rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(unit(stack), axis=-1), 1.0, rtol=1e-14)


@pytest.mark.parametrize("bad", [np.zeros(3), np.array([np.nan, 0.0, 1.0]), np.array([np.inf, 0.0, 0.0])])
def test_unit_of_a_vector_without_direction_raises(bad: np.ndarray) -> None:
    with pytest.raises(ValueError, match="cannot normalise the vector"):
        unit(bad)


def test_unit_of_a_stack_names_the_bad_row() -> None:
    stack = np.ones((3, 2, 3))
    stack[2, 1] = 0.0
    with pytest.raises(ValueError, match=r"at index \(2, 1\) \(length 0.0\)"):
        unit(stack)
