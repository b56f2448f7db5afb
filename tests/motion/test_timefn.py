"""Time functions: a known polynomial is recovered; order choice; stable basis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.motion.demo import Demonstration, load_demonstration
from pose2robot.motion.limits import YUMI_LIMITS
from pose2robot.motion.optimise import run_taught
from pose2robot.motion.record import record
from pose2robot.motion.timefn import TimeFunction, end_derivatives, fit_time_function, vandermonde_condition
from pose2robot.sequences.bvh_stream import BvhFileSource
from pose2robot.sequences.temporal import SequenceMapper

WAVE = Path(__file__).parents[2] / "examples" / "wave.bvh"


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
    # the plain fit recovers it exactly; with end conditions the data's end velocity and acceleration come
    # from a local cubic (module doc), which for this degree-6 curve is off by ~1e-4: 1e-4 rad at the samples
    for end_conditions, tol in ((False, 1e-9), (True, 2e-4)):
        tf, fits = fit_time_function(demo, orders=range(5, 10) if not end_conditions else range(9, 14),
                                     end_conditions=end_conditions)  # fmt: skip
        assert np.abs(tf(demo.t_s) - q).max() < tol
        assert all(f.order <= (9 if not end_conditions else 13) for f in fits)
        assert all(f.rms_rad < tol for f in fits)
        dense = np.linspace(0, 3, 1000)
        exact = np.stack([np.interp(dense, demo.t_s, q[:, j]) for j in range(14)], axis=1)
        assert np.abs(tf(dense) - exact).max() < 5e-3  # interpolation between samples, not an artefact


def test_end_conditions_are_the_datas() -> None:
    """The fit's end velocities and accelerations are the data's (``end_derivatives``, a local cubic)."""
    demo, _ = _demo(8, 7, noise=1e-3)
    tf, fits = fit_time_function(demo)
    for j in range(14):
        (v0, a0), (v1, a1) = end_derivatives(demo.t_s, demo.q_rad[:, j])
        ends = np.array([demo.t_s[0], demo.t_s[-1]])
        np.testing.assert_allclose(tf(ends, 1)[:, j], [v0, v1], atol=1e-8)
        np.testing.assert_allclose(tf(ends, 2)[:, j], [a0, a1], atol=1e-7)


def test_no_end_overshoot_on_a_recorded_demonstration() -> None:
    """examples/wave.bvh recorded at teach speed 0.3: the plain high-order fits accelerate past the limit at
    the window ends (the data stay below 0.3 of it), and the taught reference hits the limits in ~25 cycles;
    with end conditions the fit stays below the limit everywhere and only the 2 cycles where the reference
    starts from rest and stops at the window's end speed remain (+1 for rounding)."""
    src = BvhFileSource(WAVE, realtime=False)
    demo = record(src, lambda: src.frame_time_s, SequenceMapper(), start_s=0.0, end_s=4.0,
                  limits=YUMI_LIMITS.scaled(0.3))  # fmt: skip
    t = np.linspace(demo.t_s[0], demo.t_s[-1], 2001)
    ends = (t < t[0] + 0.1 * (t[-1] - t[0])) | (t > t[-1] - 0.1 * (t[-1] - t[0]))
    plain, _ = fit_time_function(demo, orders=range(5, 10), end_conditions=False)
    fitted, fits = fit_time_function(demo)
    ratio_plain = np.max(np.abs(plain(t, 2)[ends]) / YUMI_LIMITS.a_max_rad_s2)
    ratio = np.max(np.abs(fitted(t, 2)) / YUMI_LIMITS.a_max_rad_s2)
    assert ratio_plain > 1.0 > 0.6 > ratio
    _, ex_plain = run_taught(plain)
    _, ex = run_taught(fitted)
    assert ex_plain.limit_hits[0] > 10 and ex.limit_hits[0] <= 3
    assert max(f.rms_rad for f in fits) < np.deg2rad(0.6)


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
