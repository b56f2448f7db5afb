"""Fixed-rate pacing: step ``k`` is due at ``t0 + k * period_s`` (no drift); a step that starts more than one
period after its due time is counted ``late`` (never skipped)."""

from __future__ import annotations

import time
from collections.abc import Iterator


class Pacer:
    """``for k in Pacer(n, period_s): ...`` sleeps until each step is due; ``late`` counts the late ones."""

    def __init__(self, n: int, period_s: float) -> None:
        self.n, self.period_s, self.late = n, period_s, 0

    def __iter__(self) -> Iterator[int]:
        t0 = time.perf_counter()
        for k in range(self.n):
            due = t0 + k * self.period_s
            now = time.perf_counter()
            if now < due:
                time.sleep(due - now)
            elif now - due > self.period_s:
                self.late += 1
            yield k
