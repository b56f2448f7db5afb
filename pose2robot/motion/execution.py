"""Execution time of a joint trajectory on the emulated robot, under velocity and acceleration limits.

The robot model (pure numpy, batched over candidate trajectories): the reference ``q_ref`` is streamed one
sample per control cycle ``dt`` (the PLC emulator's 4 ms scan); each cycle the robot, state (q, v), does

    lag    = q_ref[k] - q                                   how far behind the reference it is
    v_des  = v_ff + sign(lag) min(|lag| / dt, sqrt(2 a_max |lag|))      v_ff = (q_ref[k+1] - q_ref[k]) / dt
    v      = clip(v_des, v - a_max dt, v + a_max dt), then clip to +-v_max;   q += v dt

so it follows a reference that respects the limits exactly, and otherwise lags and catches up on a braking
curve without violating its limits. (``plc/robot_sim.py`` moves at full speed with no acceleration limit;
this model adds the acceleration limit the task states — the lead may move it there.)

Execution time (the quantity paper 002 minimises, made precise): the taught path is sampled at M points
``path[0..M-1]``. A progress pointer m starts at 0 and advances while the robot is within ``path_tol_rad``
(max over joints) of ``path[m]``; the execution is complete when m reaches M (every taught point passed,
in order, the last being the end pose); its time is the execution time. The path deviation is, every cycle,
the distance (max over joints) from the robot to the nearest of ``path[0 .. m+window]`` (any taught point
not further ahead than ``window`` points); its maximum must stay within ``path_tol_rad``. (It was the
nearest of ``path[m-window .. m+window]``; where taught points bunch — the rest at both ends — m runs ahead
of the robot by more than ``window`` points at once and that measure reported up to the tolerance for a
robot exactly on the path.) A reference sample outside the position limits is refused (the PLC would
refuse it): that candidate is infeasible. ``limit_hits`` counts cycles where the reference asked for more
than the velocity or acceleration limit (the robot had to saturate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits


@dataclass(frozen=True)
class ExecutionConfig:
    """``dt_s`` control cycle; ``path_tol_rad`` the stated path tolerance (max joint deviation from the
    taught path, default 0.05 rad = 2.9 deg); ``n_path_points`` M; ``window`` path points ahead searched
    for the deviation; ``t_max_s`` give up (infeasible) after this long."""

    dt_s: float = 0.004
    path_tol_rad: float = 0.05
    n_path_points: int = 200
    window: int = 8
    t_max_s: float = 60.0

    def __post_init__(self) -> None:
        if not (self.dt_s > 0 and self.path_tol_rad > 0 and self.n_path_points >= 2 and self.window >= 1):
            raise InvalidInput(f"invalid execution config {self}")


DEFAULT_EXECUTION = ExecutionConfig()


@dataclass(frozen=True, eq=False)
class Execution:
    """Per candidate (B,): ``time_s`` (inf if never completed or infeasible), ``max_deviation_rad``,
    ``limit_hits``, ``out_of_range`` (reference left the position limits)."""

    time_s: np.ndarray
    max_deviation_rad: np.ndarray
    limit_hits: np.ndarray
    out_of_range: np.ndarray

    def feasible(self, tol_rad: float) -> np.ndarray:
        return np.isfinite(self.time_s) & (self.max_deviation_rad <= tol_rad) & ~self.out_of_range


def execute(
    q_ref: np.ndarray,
    path: np.ndarray,
    config: ExecutionConfig = DEFAULT_EXECUTION,
    limits: MotionLimits = YUMI_LIMITS,
) -> Execution:
    """Run references ``q_ref`` (B, K, n) sampled every ``config.dt_s`` (held at their last sample after K)
    against the taught ``path`` (M, n), n the robot's joints (``limits``); the robot starts at rest at
    ``q_ref[:, 0]``."""
    q_ref = np.asarray(q_ref, dtype=float)
    path = np.asarray(path, dtype=float)
    n = limits.n_joints
    if q_ref.ndim != 3 or q_ref.shape[2] != n or path.ndim != 2 or path.shape[1] != n:
        raise InvalidInput(
            f"q_ref must be (B, K, {n}) and path (M, {n}) for the {limits.robot}, got {q_ref.shape}, {path.shape}"
        )
    b, dt = len(q_ref), config.dt_s
    out_of_range = np.any((q_ref < limits.lower_rad - 1e-9) | (q_ref > limits.upper_rad + 1e-9), axis=(1, 2))
    v_ref = np.diff(q_ref, axis=1, append=q_ref[:, -1:]) / dt
    a_ref = np.diff(v_ref, axis=1, prepend=np.zeros((b, 1, n))) / dt
    hits = np.sum(
        np.any((np.abs(v_ref) > limits.v_max_rad_s * 1.001) | (np.abs(a_ref) > limits.a_max_rad_s2 * 1.001), axis=2),
        axis=1,
    )
    # a reference leaving the position range is refused before it runs (the PLC would refuse that sample and
    # the candidate is infeasible whatever the robot did before): not simulated, deviation inf
    done, dev = np.full(b, np.inf), np.full(b, np.inf)
    ok = ~out_of_range
    if ok.any():
        done[ok], dev[ok] = _track(q_ref[ok], v_ref[ok], path, config, limits)
    return Execution(done, dev, hits, out_of_range)


def _track(
    q_ref: np.ndarray, v_ref: np.ndarray, path: np.ndarray, config: ExecutionConfig, limits: MotionLimits
) -> tuple[np.ndarray, np.ndarray]:
    """The robot model on references within the range: (completion time s or inf, max deviation rad)."""
    b, k_ref, _ = q_ref.shape
    m_pts, dt, tol = len(path), config.dt_s, config.path_tol_rad
    vmax, amax = limits.v_max_rad_s, limits.a_max_rad_s2
    q, v = q_ref[:, 0].copy(), np.zeros_like(q_ref[:, 0])
    m = np.zeros(b, dtype=int)
    done = np.full(b, np.inf)
    dev = np.zeros(b)
    search = np.arange(-config.window, 6 * config.window + 1)  # around the previous nearest point
    nearest = np.zeros(b, dtype=int)
    rows = np.arange(b)
    n_ticks = int(np.ceil(config.t_max_s / dt))
    for k in range(n_ticks):
        ref_k = q_ref[:, min(k, k_ref - 1)]
        v_ff = v_ref[:, k] if k < k_ref else 0.0
        lag = ref_k - q
        v_des = v_ff + np.sign(lag) * np.minimum(np.abs(lag) / dt, np.sqrt(2.0 * amax * np.abs(lag)))
        v = np.clip(np.clip(v_des, v - amax * dt, v + amax * dt), -vmax, vmax)
        q = q + v * dt
        for _ in range(m_pts):  # advance progress over every path point now within tolerance
            active = m < m_pts
            near = np.zeros(b, dtype=bool)
            near[active] = np.max(np.abs(q[active] - path[m[active]]), axis=1) <= tol
            if not near.any():
                break
            m = m + near
        # nearest taught point not more than ``window`` ahead of the progress pointer, searched around the
        # previous nearest one (the robot moves a few points per cycle at most)
        idx = np.clip(nearest[:, None] + search[None, :], 0, m_pts - 1)
        d_all = np.max(np.abs(q[:, None, :] - path[idx]), axis=2)
        d_all = np.where(idx <= (m + config.window)[:, None], d_all, np.inf)
        j = np.argmin(d_all, axis=1)
        d = d_all[rows, j]
        nearest = idx[rows, j]
        running = ~np.isfinite(done)
        dev = np.where(running, np.maximum(dev, d), dev)
        finished = running & (m >= m_pts)
        done[finished] = (k + 1) * dt
        if np.all(np.isfinite(done)) or (k >= k_ref and not np.any(running & (np.abs(v).max(axis=1) > 1e-6))):
            break
    return done, dev
