"""Polynomial time functions of a demonstration (paper 002, Eq. 1), one per joint, in a Chebyshev basis.

For joint j, ``q_j(t) = sum_k c_jk T_k(tau)``, ``tau = 2 (t - t0) / (t1 - t0) - 1`` in [-1, 1]
(``numpy.polynomial.Chebyshev`` with ``domain=[t0, t1]``), fitted by linear least squares.

Why not paper 002's Eq. 2: a raw Vandermonde matrix in t (seconds) has columns t^0 .. t^n that are nearly
parallel on [0, T]; its condition number grows like ~(2.4)^n times T^n — for n = 9 on a 3 s demonstration
it is ~1e9, so a few float64 digits are left for the coefficients and the fitted curve depends on rounding.
Chebyshev polynomials on the scaled time are nearly orthogonal on the samples (condition number ~10 for the
same fit), so coefficients are stable and small.

**End conditions.** A least-squares polynomial is free at the ends of its window, and a Chebyshev series'
derivatives are largest there (``T_n'(1) = n^2``, ``T_n''(1) = n^2 (n^2 - 1) / 3``): unconstrained fits of
order 8..13 on the recorded demonstrations reached 1.6..3.2x the acceleration *limit* in the first and last
10 % of the window where the data's own acceleration is <= 0.3x (the taught references then hit the limit in
25..40 cycles, all at the ends; docs/motion.md). So each fit of order >= 5 is a least-squares fit *subject
to* its velocity and acceleration at both ends equalling the data's there: a cubic fitted to the samples of
the first / last ``END_WINDOW_S`` (at least 6 samples), differentiated at the end (equality-constrained least
squares, null-space method; ``end_conditions=False`` gives the plain fit). The 4 conditions take 4 degrees of
freedom, so the default candidate orders are 9..13 (5..9 free coefficients, paper 002's 5..9 orders' freedom).

Order per joint: chosen by held-out error. Every ``holdout_every``-th sample is held out, each order in
``orders`` is fitted on the rest, and the held-out RMS error decides; the smallest order within 2 % of the
best wins (the paper gives no rule; this one prefers the simpler curve). If the best is the largest order and
it still improved by > 10 % on the one below (and is above ``HOLDOUT_FLOOR_RAD``), the search widens (up to
``max_order``): the data say a higher order is needed. The chosen order is then refitted on all samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Chebyshev, Polynomial
from numpy.polynomial import chebyshev as cheb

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


#: Samples of this much time at each end give the data's end velocity and acceleration (a local cubic).
END_WINDOW_S = 0.4
#: The search does not widen past an order whose held-out error is below this (2e-5 rad = 0.001 deg, far
#: below what the robot resolves; the end conditions' local estimates leave ~1e-5 on exactly polynomial data).
HOLDOUT_FLOOR_RAD = 2e-5
#: Orders from which the end conditions apply (below, the plain least-squares fit: too few coefficients).
MIN_CONSTRAINED_ORDER = 5


def end_derivatives(t: np.ndarray, y: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    """The data's (velocity, acceleration) at the start and at the end of increasing times ``t``: a cubic
    least-squares fit to the samples within ``END_WINDOW_S`` of each end (at least 6), differentiated there."""
    out = []
    for sel, t_end in ((slice(None, None), t[0]), (slice(None, None, -1), t[-1])):
        ts, ys = t[sel], y[sel]
        n = min(len(ts), max(6, int(np.sum(np.abs(ts - t_end) <= END_WINDOW_S))))
        p = Polynomial.fit(ts[:n] - t_end, ys[:n], min(3, n - 1), domain=[-1.0, 1.0], window=[-1.0, 1.0])
        out.append((float(p.deriv(1)(0.0)), float(p.deriv(2)(0.0))))
    return out[0], out[1]


def _fit(t: np.ndarray, y: np.ndarray, order: int, domain: Sequence[float], end_conditions: bool = True) -> Chebyshev:
    """Least squares of ``order`` on ``domain``; with ``end_conditions`` (order >= 5) subject to the data's
    end velocities and accelerations (module doc)."""
    if not end_conditions or order < MIN_CONSTRAINED_ORDER:
        return Chebyshev.fit(t, y, order, domain=list(domain))
    t0, t1 = float(domain[0]), float(domain[1])
    scale = 2.0 / (t1 - t0)  # d tau / d t
    design = cheb.chebvander(2.0 * (t - t0) / (t1 - t0) - 1.0, order)
    eye = np.eye(order + 1)
    rows, values = [], []
    for tau, (v, a) in zip((-1.0, 1.0), end_derivatives(t, y), strict=True):
        rows.append([cheb.chebval(tau, cheb.chebder(e, 1)) * scale for e in eye])
        rows.append([cheb.chebval(tau, cheb.chebder(e, 2)) * scale**2 for e in eye])
        values += [v, a]
    a_mat, d = np.array(rows), np.array(values)
    # null-space method: c = c_p + N z with A c_p = d, A N = 0; z by least squares on the samples
    q_mat, r_mat = np.linalg.qr(a_mat.T, mode="complete")
    m = len(d)
    c_p = q_mat[:, :m] @ np.linalg.solve(r_mat[:m, :m].T, d)
    null = q_mat[:, m:]
    z = np.linalg.lstsq(design @ null, y - design @ c_p, rcond=None)[0]
    return Chebyshev(c_p + null @ z, domain=[t0, t1])


def fit_time_function(
    demo: Demonstration,
    orders: Sequence[int] = range(9, 14),
    holdout_every: int = 5,
    max_order: int = 20,
    end_conditions: bool = True,
) -> tuple[TimeFunction, tuple[JointFit, ...]]:
    """Fit every joint of ``demo`` (module doc); returns the time function and the per-joint report.
    ``end_conditions``: match the data's end velocities and accelerations (module doc; False: plain fit)."""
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
                s = _fit(t[~held], q[~held, j], n, domain, end_conditions)
                err[n] = float(np.sqrt(np.mean((s(t[held]) - q[held, j]) ** 2)))
            top = max(err)
            improving = top - 1 in err and err[top] < 0.9 * err[top - 1] and min(err, key=lambda k: err[k]) == top
            widen = top < max_order and improving and err[top] > HOLDOUT_FLOOR_RAD
            candidates = [top + 1] if widen and (~held).sum() > top + 2 else []
        best = min(err.values())
        order = min(n for n, e in err.items() if e <= 1.02 * best + 1e-12)
        s = _fit(t, q[:, j], order, domain, end_conditions)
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
