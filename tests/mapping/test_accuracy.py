"""Accuracy type I / II (paper 001, Eqs. 20–22) checked by hand against the definition documented in
pose2robot/mapping/accuracy.py: each arm is brought to the canonical arm (shoulder at 0, its segment
directions, upper arm 0.186/0.332 and forearm 0.146/0.332 of 60 cm), 7 equidistant control points, the
6th-degree Bezier curve's samples P_i = C(i/6), E = (1/d) Σ |P_i − P'_i|_cm · 100 with d = 30, and
accuracy = 100 − (E_left + E_right) / 2."""

from __future__ import annotations

from math import comb, sqrt

import numpy as np
import pytest

from pose2robot.mapping.accuracy import accuracy, arm_accuracy

DOWN = np.array([[0.0, 0, 0], [0, 0, -0.3], [0, 0, -0.55]])  # straight arm hanging down (m)
FORWARD = np.array([[0.0, 0, 0], [0.3, 0, 0], [0.55, 0, 0]])  # straight arm pointing forward
BENT = np.array([[0.0, 0, 0], [0, 0, -0.3], [0.25, 0, -0.3]])  # upper arm down, forearm forward


def _samples_by_hand(upper_dir: np.ndarray, fore_dir: np.ndarray, length_cm: float = 60.0) -> np.ndarray:
    """The documented construction written out: canonical arm, 7 points every L/6 of arc length, Bezier."""
    a = length_cm * 0.186 / 0.332
    cps = []
    for i in range(7):
        s = length_cm * i / 6
        cps.append(s * upper_dir if s <= a else a * upper_dir + (s - a) * fore_dir)
    return np.array(
        [sum(comb(6, i) * u**i * (1 - u) ** (6 - i) * cps[i] for i in range(7)) for u in (k / 6 for k in range(7))]
    )


def test_straight_down_vs_straight_forward_in_closed_form() -> None:
    """Both arms straight: the samples are 10k cm along each arm (k = 0..6), 10k·√2 cm apart, so
    E = Σ 10k√2 / 30 · 100 = 700√2 % and the mean sample distance is 30√2 cm."""
    acc = arm_accuracy(DOWN, FORWARD)
    assert acc.error_pct == pytest.approx(700 * sqrt(2), rel=1e-12)
    assert acc.accuracy_pct == pytest.approx(100 - 700 * sqrt(2), rel=1e-12)
    assert acc.mean_position_error_mm == pytest.approx(300 * sqrt(2), rel=1e-12)
    assert acc.upper_arm_direction_error_deg == pytest.approx(90.0)
    assert acc.forearm_direction_error_deg == pytest.approx(90.0)


def test_bent_vs_straight_by_hand() -> None:
    down, fwd = np.array([0.0, 0, -1]), np.array([1.0, 0, 0])
    p_bent = _samples_by_hand(down, fwd)
    p_straight = _samples_by_hand(down, down)
    dist = np.linalg.norm(p_bent - p_straight, axis=1)
    acc = arm_accuracy(BENT, DOWN)
    assert acc.error_pct == pytest.approx(dist.sum() / 30 * 100, rel=1e-12)
    assert acc.mean_position_error_mm == pytest.approx(dist.mean() * 10, rel=1e-12)
    assert acc.upper_arm_direction_error_deg == pytest.approx(0.0, abs=1e-6)
    assert acc.forearm_direction_error_deg == pytest.approx(90.0)
    assert 0 < acc.error_pct < 700 * sqrt(2)  # half the arm agrees: less than the all-wrong case


def test_combined_figure_is_100_minus_mean_error() -> None:
    """Eq. 21/22 with one identical arm and one very different one."""
    acc = accuracy({"left": DOWN, "right": DOWN}, {"left": DOWN, "right": FORWARD})
    assert acc.left.error_pct == 0.0
    assert acc.mean_pct == pytest.approx(100 - 700 * sqrt(2) / 2, rel=1e-12)
    out = acc.to_json()
    assert out["left"] == 100.0 and out["right"] == pytest.approx(100 - 700 * sqrt(2))
    assert out["mean"] == pytest.approx(acc.mean_pct)


def test_only_directions_matter_not_lengths_or_position() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        arm = rng.normal(size=(3, 3))
        other = np.stack(
            [arm[0], arm[0] + 2.5 * (arm[1] - arm[0]), arm[0] + 2.5 * (arm[1] - arm[0]) + 0.3 * (arm[2] - arm[1])]
        ) + rng.normal(size=3)
        assert arm_accuracy(arm, other).error_pct == pytest.approx(0.0, abs=1e-9)


def test_error_scales_with_d_and_arm_length() -> None:
    base = arm_accuracy(BENT, FORWARD).error_pct
    assert arm_accuracy(BENT, FORWARD, d=60.0).error_pct == pytest.approx(base / 2)
    assert arm_accuracy(BENT, FORWARD, arm_length_cm=30.0).error_pct == pytest.approx(base / 2)


def test_error_is_symmetric() -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        assert arm_accuracy(a, b).error_pct == pytest.approx(arm_accuracy(b, a).error_pct, rel=1e-12)
