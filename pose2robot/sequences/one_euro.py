"""One-Euro filter (Casiez, Roussel, Vogel, CHI 2012) on a vector of joint angles.

Per component, with the time step ``dt`` of each sample::

    alpha(fc) = 1 / (1 + 1 / (2 pi fc dt))                  smoothing factor of a first-order low-pass
    dx_hat    = lowpass(dx = (x - x_prev_hat) / dt, alpha(d_cutoff_hz))
    fc        = min_cutoff_hz + beta * |dx_hat|              cutoff rises with speed: less lag when moving
    x_hat     = lowpass(x, alpha(fc))

Written here (30 lines) rather than taken from the ``oneeurofilter`` package: that package filters one
scalar per object with its own clock; the pipeline needs all 14 joints in one numpy step with the frame's
dt, and the output must be bit-reproducible in tests. Each output is a convex combination of the previous
output and the input, so a filtered value never leaves the range of its inputs (joint limits hold).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput


@dataclass(frozen=True)
class OneEuroConfig:
    """``min_cutoff_hz``: cutoff at rest (lower = smoother, more lag at low speed); ``beta`` (s/rad): how fast
    the cutoff rises with speed (higher = less lag in fast moves); ``d_cutoff_hz``: cutoff of the speed
    estimate. Defaults: chosen on the training takes (docs/motion.md, "Stability")."""

    min_cutoff_hz: float = 3.0
    beta: float = 0.1
    d_cutoff_hz: float = 2.0

    def __post_init__(self) -> None:
        if not (self.min_cutoff_hz > 0 and self.beta >= 0 and self.d_cutoff_hz > 0):
            raise InvalidInput(f"One-Euro needs min_cutoff_hz > 0, beta >= 0, d_cutoff_hz > 0, got {self}")


def _alpha(cutoff_hz: np.ndarray | float, dt_s: float) -> np.ndarray | float:
    return 1.0 / (1.0 + 1.0 / (2.0 * np.pi * cutoff_hz * dt_s))


class OneEuroFilter:
    """Stateful filter of (n,) vectors; the first sample passes through unchanged."""

    def __init__(self, config: OneEuroConfig = OneEuroConfig()) -> None:
        self.config = config
        self._x: np.ndarray | None = None
        self._dx: np.ndarray | None = None

    def reset(self) -> None:
        self._x = self._dx = None

    def __call__(self, x: np.ndarray, dt_s: float) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if not dt_s > 0:
            raise InvalidInput(f"One-Euro filter needs dt_s > 0, got {dt_s}")
        if self._x is None or self._dx is None:
            self._x, self._dx = x.copy(), np.zeros_like(x)
            return x.copy()
        c = self.config
        a_d = _alpha(c.d_cutoff_hz, dt_s)
        self._dx = self._dx + a_d * ((x - self._x) / dt_s - self._dx)
        a = _alpha(c.min_cutoff_hz + c.beta * np.abs(self._dx), dt_s)
        self._x = self._x + a * (x - self._x)
        return self._x.copy()
