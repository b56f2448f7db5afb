"""Polynomial time functions of a demonstration (paper 002, Eq. 1), one per joint, in a Chebyshev basis.

For joint j, ``q_j(t) = sum_k c_jk T_k(tau)``, ``tau = 2 (t - t0) / (t1 - t0) - 1`` in [-1, 1]
(``numpy.polynomial.Chebyshev`` with ``domain=[t0, t1]``), fitted by linear least squares.

Why not paper 002's Eq. 2: a raw Vandermonde matrix in t (seconds) has columns t^0 .. t^n that are nearly
parallel on [0, T]; its condition number grows like ~(2.4)^n times T^n — for n = 9 on a 3 s demonstration
it is ~1e9, so a few float64 digits are left for the coefficients and the fitted curve depends on rounding.
Chebyshev polynomials on the scaled time are nearly orthogonal on the samples (condition number ~10 for the
same fit), so coefficients are stable and small.

Order per joint: chosen by held-out error. Every ``holdout_every``-th sample is held out, each order in
``orders`` (paper 002's 5..9) is fitted on the rest, and the held-out RMS error decides; the smallest order
within 2 % of the best wins (the paper gives no rule; this one prefers the simpler curve). If the best is the
largest order and it still improved by > 10 % on the one below, the search widens (up to ``max_order``): the
data say a higher order is needed. The chosen order is then refitted on all samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Chebyshev, Polynomial

from pose2robot.errors import InvalidInput
from pose2robot.motion.demo import Demonstration, robot_joint_names


@dataclass(frozen=True, eq=False)
class TimeFunction:
    """One Chebyshev series per joint on ``[t0_s, t1_s]``; ``series[j]`` a ``numpy.polynomial.Chebyshev``;
    ``robot`` the profile whose joints they are, in its order (default yumi, 14)."""

    series: tuple[Chebyshev, ...]
    robot: str = "yumi"

    def __post_init__(self) -> None:
        n = len(robot_joint_names(self.robot))
        if len(self.series) != n:
            raise InvalidInput(f"a {self.robot} time function needs {n} joint series, got {len(self.series)}")
        domains = {tuple(s.domain) for s in self.series}
        if len(domains) != 1:
            raise InvalidInput("all joint series of a time function must share one time domain")

    @property
    def t0_s(self) -> float:
        return float(self.series[0].domain[0])

    @property
    def t1_s(self) -> float:
        return float(self.series[0].domain[1])

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s

    @property
    def orders(self) -> tuple[int, ...]:
        return tuple(s.degree() for s in self.series)

    def __call__(self, t_s: np.ndarray, derivative: int = 0) -> np.ndarray:
        """(N, n) joint values (or their ``derivative``-th time derivative) at times ``t_s`` (N,)."""
        t = np.asarray(t_s, dtype=float)
        return np.stack([(s.deriv(derivative) if derivative else s)(t) for s in self.series], axis=-1)

    def monomials(self) -> tuple[np.ndarray, ...]:
        """Per joint, paper 002's coefficients a_0..a_n of Eq. 1 (powers of t in seconds)."""
        span = [self.t0_s, self.t1_s]
        return tuple(s.convert(kind=Polynomial, domain=span, window=span).coef for s in self.series)

    def to_json(self) -> dict:
        return {
            "format": "pose2robot.time_function/1",
            "robot": self.robot,
            "basis": "chebyshev",
            "domain_s": [self.t0_s, self.t1_s],
            "joints": {
                n: [float(c) for c in s.coef] for n, s in zip(robot_joint_names(self.robot), self.series, strict=True)
            },
        }

    @classmethod
    def from_json(cls, data: dict) -> TimeFunction:
        robot = str(data.get("robot", "yumi")) if isinstance(data, dict) else "yumi"  # no robot: a YuMi file
        names = robot_joint_names(robot)
        try:
            if data["format"] != "pose2robot.time_function/1" or data["basis"] != "chebyshev":
                raise KeyError("format")
            domain = [float(v) for v in data["domain_s"]]
            series = tuple(Chebyshev(np.array(data["joints"][n], dtype=float), domain=domain) for n in names)
        except (KeyError, TypeError, ValueError):
            raise InvalidInput(
                "not a time function: expected {format: pose2robot.time_function/1, basis: chebyshev, domain_s, "
                f"joints: {{name: coefficients}}}} for the joints {list(names)}"
            ) from None
        return cls(series, robot)


@dataclass(frozen=True)
class JointFit:
    """Per joint: chosen ``order``, ``holdout_rms_rad`` per tried order, ``rms_rad``/``max_rad`` of the final
    fit on all samples."""

    order: int
    holdout_rms_rad: dict[int, float]
    rms_rad: float
    max_rad: float


def _fit(t: np.ndarray, y: np.ndarray, order: int, domain: Sequence[float]) -> Chebyshev:
    return Chebyshev.fit(t, y, order, domain=list(domain))


def fit_time_function(
    demo: Demonstration,
    orders: Sequence[int] = range(5, 10),
    holdout_every: int = 5,
    max_order: int = 20,
) -> tuple[TimeFunction, tuple[JointFit, ...]]:
    """Fit every joint of ``demo`` (module doc); returns the time function and the per-joint report."""
    orders = sorted(set(int(o) for o in orders))
    if not orders or orders[0] < 0 or holdout_every < 2:
        raise InvalidInput(f"orders must be integers >= 0 and holdout_every >= 2, got {orders}, {holdout_every}")
    t, q = demo.t_s, demo.q_rad
    held = np.zeros(len(t), dtype=bool)
    held[holdout_every // 2 :: holdout_every] = True
    held[[0, -1]] = False  # the ends stay in the fit: extrapolating past them is not the question
    if (~held).sum() <= max(orders) + 1:
        raise InvalidInput(f"{len(t)} samples are too few to fit order {max(orders)} with held-out samples")
    domain = (float(t[0]), float(t[-1]))
    series, fits = [], []
    for j in range(q.shape[1]):
        err: dict[int, float] = {}
        candidates = list(orders)
        while candidates:
            for n in candidates:
                s = _fit(t[~held], q[~held, j], n, domain)
                err[n] = float(np.sqrt(np.mean((s(t[held]) - q[held, j]) ** 2)))
            top = max(err)
            improving = top - 1 in err and err[top] < 0.9 * err[top - 1] and min(err, key=lambda k: err[k]) == top
            widen = top < max_order and improving
            candidates = [top + 1] if widen and (~held).sum() > top + 2 else []
        best = min(err.values())
        order = min(n for n, e in err.items() if e <= 1.02 * best + 1e-12)
        s = _fit(t, q[:, j], order, domain)
        resid = s(t) - q[:, j]
        series.append(s)
        fits.append(JointFit(order, err, float(np.sqrt(np.mean(resid**2))), float(np.max(np.abs(resid)))))
    return TimeFunction(tuple(series), demo.robot), tuple(fits)


def vandermonde_condition(t_s: np.ndarray, order: int) -> tuple[float, float]:
    """Condition numbers of paper 002's raw Vandermonde matrix (Eq. 2) and of our Chebyshev design matrix."""
    t = np.asarray(t_s, dtype=float)
    raw = np.vander(t, order + 1)
    tau = 2 * (t - t[0]) / (t[-1] - t[0]) - 1
    cheb = np.polynomial.chebyshev.chebvander(tau, order)
    return float(np.linalg.cond(raw)), float(np.linalg.cond(cheb))
