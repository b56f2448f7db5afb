"""Execution-time optimisation of a taught time function: (a) paper 002's Algorithm 1 and (b) ours.

Both are black-box searches scored by ``execution.execute`` (the emulated robot under velocity and
acceleration limits, the stated path tolerance); every scored candidate counts as one evaluation.

(a) **Algorithm 1 as printed**: the time function in paper 002's representation (Eq. 1: monomials in t,
seconds, from ``TimeFunction.monomials``), executed at its own timing. 300 outer iterations x 20 inner
evaluations; each inner candidate adds noise to every coefficient, ``a'_k = a_k + eps_k``; the best of the 20
replaces the current function if it is faster. The paper does not give the noise; here
``eps_k ~ N(0, (sigma_rel |a_k|)^2)`` (relative, since the a_k span many decades).

(b) **Ours: a forward/backward pass along the taught path, then CMA-ES on the limits it is given**. The
taught path P(s) = q(t0 + s T), s in [0, 1], is kept; only the timing changes. The timing is the path speed
squared ``x = s_dot^2`` at N + 1 knots (constant path acceleration per segment, rest to rest). Start:
``path_timing.forward_backward``, the fastest profile under the joint velocity and acceleration limits at
the knots (a numerical-integration TOPP written here; ``toppra`` stays the independent bound (c)), with one
margin ``m`` on the limits, bisected until the robot model finds neither a limit hit nor a path deviation
(the knots do not see what happens between them). Then CMA-ES (``cma``) on the log of the limit scale at
``controls`` points along the path (interpolated between them), each candidate again a forward/backward
pass, scored by the robot model's execution time with a penalty for deviation or limit hits; ``budget``
evaluations in all, every one judged by ``execution.execute`` (the optimiser never trusts its own limits).
Since the path is the taught one, only tracking can make the robot leave it.

(b) never returns a slower result than the taught one: when no candidate is faster than the taught
execution (``t_taught_s``), the result is the taught reference at its own timing with ``kept_taught`` set.
That happens for a demonstration that is already at (or beyond) the limits: the taught execution is
measured as taught, and a taught reference that asks for more than the limits is followed by the robot model
with a small lag (its ``limit_hits`` counted, allowed within the path tolerance), while every (b) candidate
must have zero limit hits and the pass is given a margin below the limits (a demonstration that
accelerates bang-bang at the acceleration limit is faster than any candidate that respects it everywhere).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.motion.execution import DEFAULT_EXECUTION, Execution, ExecutionConfig, execute
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits
from pose2robot.motion.path_timing import acceleration_bound, forward_backward, velocity_bound
from pose2robot.motion.timefn import TimeFunction

log = logging.getLogger(__name__)


@dataclass
class OptimisationResult:
    """``best_time_s`` after each evaluation (``history_s``, best-so-far, inf while none is feasible),
    the final reference ``q_ref`` (K, 14) every ``dt_s``, and its execution."""

    method: str
    t_taught_s: float
    best_time_s: float
    evaluations: int
    history_s: list[float] = field(default_factory=list)
    q_ref: np.ndarray | None = None
    execution: Execution | None = None
    kept_taught: bool = False  #: no candidate beat the taught execution: the result is the taught reference

    @property
    def shortening(self) -> float:
        return 1.0 - self.best_time_s / self.t_taught_s


def path_points(tf: TimeFunction, n: int) -> np.ndarray:
    """The taught path: (n, 14) samples of the time function, equally spaced in time."""
    return tf(np.linspace(tf.t0_s, tf.t1_s, n))


def taught_reference(tf: TimeFunction, dt_s: float) -> np.ndarray:
    """(K, 14) the time function at its own timing, one sample per cycle (last sample at t1)."""
    t = np.append(np.arange(tf.t0_s, tf.t1_s, dt_s), tf.t1_s)
    return tf(t)


def run_taught(
    tf: TimeFunction, config: ExecutionConfig = DEFAULT_EXECUTION, limits: MotionLimits = YUMI_LIMITS
) -> tuple[np.ndarray, Execution]:
    q_ref = taught_reference(tf, config.dt_s)
    return q_ref, execute(q_ref[None], path_points(tf, config.n_path_points), config, limits)


class _Tracker:
    """Counts evaluations and keeps the best feasible candidate and the best-so-far history."""

    def __init__(self, method: str, t_taught: float, tol: float) -> None:
        self.result = OptimisationResult(method, t_taught, np.inf, 0)
        self.tol = tol

    def score(self, q_ref: np.ndarray, run: Callable[[np.ndarray], Execution]) -> Execution:
        ex = run(q_ref)
        ok = ex.feasible(self.tol) & (ex.limit_hits == 0)
        for i in range(len(ex.time_s)):
            self.result.evaluations += 1
            if ok[i] and ex.time_s[i] < self.result.best_time_s:
                self.result.best_time_s = float(ex.time_s[i])
                self.result.q_ref = q_ref[i].copy()
                self.result.execution = Execution(*(np.asarray(a)[i : i + 1] for a in vars(ex).values()))
            self.result.history_s.append(self.result.best_time_s)
        return ex


def algorithm1(
    tf: TimeFunction,
    t_taught_s: float,
    *,
    outer: int = 300,
    inner: int = 20,
    sigma_rel: float = 1e-3,
    seed: int = 0,
    config: ExecutionConfig = DEFAULT_EXECUTION,
    limits: MotionLimits = YUMI_LIMITS,
    progress: Callable[[int], None] | None = None,
) -> OptimisationResult:
    """(a) paper 002's Algorithm 1 (module doc). Candidates run at the function's own timing on [t0, t1]."""
    rng = np.random.default_rng(seed)
    path = path_points(tf, config.n_path_points)
    t = np.append(np.arange(tf.t0_s, tf.t1_s, config.dt_s), tf.t1_s)
    order = max(tf.orders)
    powers = t[:, None] ** np.arange(order + 1)[None, :]  # (K, n+1), Eq. 1's t^k
    coef = np.zeros((len(tf.series), order + 1))
    for j, c in enumerate(tf.monomials()):
        coef[j, : len(c)] = c
    tracker = _Tracker("algorithm1", t_taught_s, config.path_tol_rad)
    tracker.result.best_time_s = t_taught_s  # T_0: the taught function, already executed by the caller
    best_t = t_taught_s
    for j in range(outer):
        noisy = coef[None] + rng.normal(size=(inner, *coef.shape)) * sigma_rel * np.abs(coef)[None]
        q_ref = np.einsum("kn,bjn->bkj", powers, noisy)
        ex = tracker.score(q_ref, lambda q: execute(q, path, config, limits))
        ok = ex.feasible(config.path_tol_rad) & (ex.limit_hits == 0)
        times = np.where(ok, ex.time_s, np.inf)
        i = int(np.argmin(times))
        if times[i] < best_t:
            best_t, coef = float(times[i]), noisy[i]
        if progress is not None:
            progress(j)
    return tracker.result


class TimeScaling:
    """Reference trajectories along the taught path for speed profiles ``x = s_dot^2`` at K + 1 knots."""

    def __init__(self, tf: TimeFunction, knots: int, dt_s: float) -> None:
        if knots < 2:
            raise InvalidInput(f"need >= 2 time-scaling segments, got {knots}")
        self.tf, self.k, self.dt = tf, knots, dt_s
        self.s_knots = np.linspace(0.0, 1.0, knots + 1)

    def path(self, s: np.ndarray, derivative: int = 0) -> np.ndarray:
        """P(s) and its s-derivatives, (..., 14)."""
        t = self.tf.t0_s + np.clip(s, 0.0, 1.0) * self.tf.duration_s
        return self.tf(t, derivative) * self.tf.duration_s**derivative

    def velocity_bound(self, limits: MotionLimits) -> np.ndarray:
        """(K + 1,) x_v at the knots (ends 0), the largest s_dot^2 with every |P'_j s_dot| <= v_max_j."""
        dense = np.linspace(0, 1, 8 * self.k + 1)
        d = np.abs(self.path(dense, 1))
        x = np.min((limits.v_max_rad_s / np.maximum(d, 1e-9)) ** 2, axis=1)
        x_knots = np.array([x[max(0, 8 * i - 4) : 8 * i + 5].min() for i in range(self.k + 1)])
        x_knots[[0, -1]] = 0.0
        return x_knots

    def references(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, T, 14) references and (B,) durations for speed profiles ``x`` (B, K + 1) (x >= 0)."""
        x = np.maximum(np.atleast_2d(x), 0.0)
        ds = 1.0 / self.k
        sd = np.sqrt(x)
        seg_t = 2.0 * ds / np.maximum(sd[:, :-1] + sd[:, 1:], 1e-12)
        t_knots = np.concatenate([np.zeros((len(x), 1)), np.cumsum(seg_t, axis=1)], axis=1)
        durations = t_knots[:, -1]
        n = int(np.ceil(durations.max() / self.dt)) + 1
        t = np.arange(n) * self.dt
        s_all = np.empty((len(x), n))
        for b in range(len(x)):
            i = np.clip(np.searchsorted(t_knots[b], t, side="right") - 1, 0, self.k - 1)
            tau = t - t_knots[b, i]
            acc = (x[b, i + 1] - x[b, i]) / (2.0 * ds)
            s_all[b] = np.where(t >= durations[b], 1.0, self.s_knots[i] + sd[b, i] * tau + 0.5 * acc * tau**2)
        return self.path(np.clip(s_all, 0.0, 1.0)), durations


def ours(
    tf: TimeFunction,
    t_taught_s: float,
    *,
    budget: int = 600,
    segments: int = 200,
    controls: int = 8,
    seed: int = 0,
    config: ExecutionConfig = DEFAULT_EXECUTION,
    limits: MotionLimits = YUMI_LIMITS,
    progress: Callable[[int], None] | None = None,
) -> OptimisationResult:
    """(b) forward/backward pass along the taught path + CMA-ES on the limits it is given (module doc), at
    most ``budget`` evaluations, each one judged by the robot model (``execution.execute``)."""
    import cma  # the optimiser's only user

    path = path_points(tf, config.n_path_points)
    scaling = TimeScaling(tf, segments, config.dt_s)
    tracker = _Tracker("ours", t_taught_s, config.path_tol_rad)
    run = lambda q: execute(q, path, config, limits)  # noqa: E731
    s = scaling.s_knots
    dp, ddp = scaling.path(s, 1), scaling.path(s, 2)
    # the pass's admissible speeds for limits scaled by f(s): velocity bound x f^2, acceleration bound x f
    # (scaling the limits by f scales the admissible (x, u) polygon by f), so both are computed once
    x_v1 = velocity_bound(dp, limits.v_max_rad_s)
    x_a1 = acceleration_bound(dp, ddp, limits.a_max_rad_s2, x_v1 * 4.0)
    s_ctrl = np.linspace(0.0, 1.0, controls)

    def profiles(theta: np.ndarray) -> np.ndarray:
        rows = []
        for th in np.atleast_2d(theta):
            f = np.exp(np.interp(s, s_ctrl, th))
            res = forward_backward(
                dp, ddp, limits.v_max_rad_s * f[:, None], limits.a_max_rad_s2 * f[:, None],
                x_max=np.minimum(x_v1 * f**2, x_a1 * f),
            )  # fmt: skip
            rows.append(res.x)
        return np.array(rows)

    def score(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q_ref, durations = scaling.references(profiles(theta))
        ex = tracker.score(q_ref, run)
        if progress is not None:
            progress(tracker.result.evaluations)
        over = (
            np.minimum(np.maximum(ex.max_deviation_rad / config.path_tol_rad - 1.0, 0.0), 100.0) + 0.01 * ex.limit_hits
        )
        t = np.where(np.isfinite(ex.time_s), ex.time_s, 2.0 * durations + 1.0)
        f = t * (1.0 + 2.0 * over) + (over > 0) * 0.05 + ex.out_of_range * 100.0
        return f, ex.feasible(config.path_tol_rad) & (ex.limit_hits == 0)

    # 1. one margin on the limits: the full limits, else bisection between a feasible and an infeasible one
    lo, hi, m = 0.0, 1.0, 1.0
    for _ in range(10):
        ok = bool(score(np.full((1, controls), np.log(m)))[1][0])
        lo, hi = (m, hi) if ok else (lo, m)
        if (ok and m == 1.0) or (lo > 0 and hi - lo < 0.01):
            break
        m = 0.5 * (lo + hi) if lo > 0 else 0.5 * hi
    m0 = lo if lo > 0 else 0.5 * hi
    # 2. CMA-ES on the log limit scale at ``controls`` points along the path (more where there is slack)
    remaining = budget - tracker.result.evaluations
    if remaining > 0:
        lo_b, hi_b = np.log(0.01), np.log(1.2)
        opts = {"seed": seed + 1, "maxfevals": remaining, "verbose": -9, "bounds": [lo_b, hi_b]}
        x0 = np.full(controls, np.clip(np.log(m0), lo_b + 1e-6, hi_b - 1e-6))
        es = cma.CMAEvolutionStrategy(x0, 0.03, opts)
        while not es.stop() and tracker.result.evaluations < budget:
            cand = es.ask(number=min(es.popsize, budget - tracker.result.evaluations))
            if len(cand) < es.popsize:  # the budget ends mid-generation: score the last ones, stop
                score(np.array(cand))
                break
            es.tell(cand, score(np.array(cand))[0].tolist())
    result = tracker.result
    if not result.best_time_s < t_taught_s and np.isfinite(t_taught_s):
        # nothing faster than the taught execution: return the taught timing itself (module doc)
        q_taught, ex_taught = run_taught(tf, config, limits)
        result.best_time_s, result.q_ref, result.execution = float(ex_taught.time_s[0]), q_taught, ex_taught
        result.kept_taught = True
        log.info("ours: %d evaluations, none faster than taught %.3f s: kept taught", result.evaluations, t_taught_s)
    else:
        log.info("ours: %d evaluations, best %.3f s", result.evaluations, result.best_time_s)
    return result
