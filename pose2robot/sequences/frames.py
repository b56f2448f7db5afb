"""One interface for every motion source: an iterator of :class:`Frame` with a lifecycle.

::

    with BvhFileSource("take.bvh.gz") as source:        # or BvhStreamSource / VideoSource
        for frame in source:                               # frame.p_m (15, 3) or None (no person)
            ...

A source yields frames in order. ``Frame.index`` is the source's own frame number (a gap means the source
lost frames before they reached us: counted by the consumer, never hidden); ``t_s`` the frame's time in
the motion (s from the first frame); ``received_s`` the local ``time.perf_counter()`` when the frame became
available (the start of the frame-received -> PLC-ack latency). ``frame_time_s`` is the nominal period.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pose2robot.errors import InvalidInput


@dataclass(frozen=True, eq=False)
class Frame:
    """One frame: ``p_m`` (15, 3) skeleton in metres (any rigid frame, z up for mocap) or None."""

    index: int
    t_s: float
    p_m: np.ndarray | None
    received_s: float

    def __post_init__(self) -> None:
        if self.p_m is not None:
            p = np.asarray(self.p_m, dtype=float)
            if p.shape != (15, 3) or not np.all(np.isfinite(p)):
                raise InvalidInput(f"frame {self.index}: skeleton must be finite (15, 3), got {p.shape}")
            object.__setattr__(self, "p_m", p)


class FrameSource(Protocol):
    """What the per-frame pipeline consumes (``sequences.pipeline``)."""

    frame_time_s: float
    name: str

    def __iter__(self) -> Iterator[Frame]: ...

    def close(self) -> None: ...


class SourceBase:
    """Context-manager lifecycle shared by the sources (``close`` is idempotent)."""

    frame_time_s: float = 1.0 / 30.0
    name: str = "source"

    def __enter__(self) -> SourceBase:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:  # pragma: no cover - overridden where there is something to release
        pass

    def __iter__(self) -> Iterator[Frame]:  # pragma: no cover - overridden
        raise NotImplementedError
