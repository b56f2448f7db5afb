"""Time functions: a known polynomial is recovered; order choice; stable basis."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.motion.demo import Demonstration, load_demonstration
from pose2robot.motion.timefn import TimeFunction, fit_time_function, vandermonde_condition


def _demo(poly_deg: int, seed: int, n: int = 120, noise: float = 0.0) -> tuple[Demonstration, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 3.0, n)
    coef = rng.normal(size=(14, poly_deg + 1)) * 0.3 / (1.5 ** np.arange(poly_deg + 1))
    q = np.stack([np.polynomial.polynomial.polyval(t - 1.5, c) for c in coef], axis=1) * 0.2
    q[:, 4:7] = 0.0
    return Demonstration(t, q + noise * rng.normal(size=q.shape)), q


@pytest.mark.parametrize("seed", range(3))
def test_fit_recovers_a_known_polynomial(seed: int) -> None:
    demo, q = _demo(6, seed)
    tf, fits = fit_time_function(demo)
    assert np.abs(tf(demo.t_s) - q).max() < 1e-9
    assert all(5 <= f.order <= 9 for f in fits)
    assert all(f.rms_rad < 1e-9 for f in fits)
    dense = np.linspace(0, 3, 1000)
    exact = np.stack([np.interp(dense, demo.t_s, q[:, j]) for j in range(14)], axis=1)
    assert np.abs(tf(dense) - exact).max() < 5e-3  # interpolation between samples, not an artefact


def test_order_choice_widens_when_the_data_need_it() -> None:
    demo, _ = _demo(13, 4, n=200)
    _, fits = fit_time_function(demo, orders=range(5, 10))
    assert max(f.order for f in fits) > 9


def test_json_round_trip(tmp_path) -> None:
    demo, _ = _demo(5, 1)
    demo.save(tmp_path / "d.json")
    back = load_demonstration(tmp_path / "d.json")
    assert np.allclose(back.q_rad, demo.q_rad, atol=1e-7)
    tf, _ = fit_time_function(back)
    tf2 = TimeFunction.from_json(tf.to_json())
    assert np.allclose(tf2(back.t_s), tf(back.t_s))


def test_chebyshev_is_better_conditioned_than_the_vandermonde() -> None:
    raw, cheb = vandermonde_condition(np.linspace(0, 3, 213), 9)
    assert cheb < 100 < 1e6 < raw


def test_bad_demonstrations_are_refused(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="strictly increasing"):
        Demonstration(np.array([0.0, 0.0, 1.0]), np.zeros((3, 14)))
    q = np.zeros((3, 14))
    q[1, 0] = 4.0
    with pytest.raises(InvalidInput, match="outside the joint limits"):
        Demonstration(np.array([0.0, 1.0, 2.0]), q)
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(InvalidInput, match="not a demonstration"):
        load_demonstration(tmp_path / "x.json")
