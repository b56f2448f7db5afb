"""The live loop: frames -> SequenceMapper -> OnlineLimiter -> a sink (the PLC), with deadline accounting.

Per frame k, received at ``r_k`` (``Frame.received_s``), the deadline is ``r_k + period`` (the source's
frame time): the next frame is due then. The frame is done when the sink returns (for the PLC: the
acknowledged read-back). ``latency = done - r_k``; a frame done after its deadline is counted in ``missed``
and still delivered (every frame is mapped and sent, none is skipped). Frames the source never delivered
(gaps in its counter) are counted in ``lost``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits
from pose2robot.motion.online import OnlineLimiter
from pose2robot.sequences.frames import Frame
from pose2robot.sequences.temporal import SequenceMapper


class JointSink(Protocol):
    """Where commands go: ``send(q (14,) rad)`` returns once delivered (the PLC: acknowledged)."""

    def send(self, q_rad: np.ndarray) -> None: ...


class PlcSink:
    """A connected ``PlcClient`` as a sink (its public ``send_targets``: checked, step-limited, acknowledged)."""

    def __init__(self, client, timeout_s: float = 0.5) -> None:  # noqa: ANN001 - plc.client.PlcClient
        self.client, self.timeout_s = client, timeout_s

    def send(self, q_rad: np.ndarray) -> None:
        self.client.send_targets(q_rad, timeout_s=self.timeout_s)

    def q_actual_rad(self) -> np.ndarray:
        return self.client.read_feedback().q_actual_rad


class NullSink:
    """Keeps the commands (for record, benchmarks and tests)."""

    def __init__(self) -> None:
        self.commands: list[np.ndarray] = []

    def send(self, q_rad: np.ndarray) -> None:
        self.commands.append(np.array(q_rad))


@dataclass
class DeadlineCounter:
    """Frame accounting: ``frames`` processed, ``missed`` deadlines, ``lost`` frames (source gaps),
    ``latencies_s`` per frame (received -> delivered)."""

    frames: int = 0
    missed: int = 0
    lost: int = 0
    latencies_s: list[float] = field(default_factory=list)
    _next_index: int | None = None

    def observe(self, frame: Frame, done_s: float, period_s: float) -> bool:
        """Count one delivered frame; True if it missed its deadline."""
        if self._next_index is not None and frame.index > self._next_index:
            self.lost += frame.index - self._next_index
        self._next_index = frame.index + 1
        self.frames += 1
        latency = done_s - frame.received_s
        self.latencies_s.append(latency)
        late = latency > period_s
        self.missed += late
        return late

    def summary(self) -> dict[str, float | int]:
        lat = np.array(self.latencies_s) * 1e3 if self.latencies_s else np.zeros(1)
        return {
            "frames": self.frames,
            "missed_deadlines": self.missed,
            "lost_frames": self.lost,
            "latency_ms_median": round(float(np.median(lat)), 3),
            "latency_ms_p99": round(float(np.percentile(lat, 99)), 3),
            "latency_ms_max": round(float(lat.max()), 3),
        }


@dataclass
class LiveResult:
    counter: DeadlineCounter
    rate_limited_frames: int
    duration_s: float
    q_commands_rad: list[np.ndarray]

    def summary(self) -> dict[str, float | int]:
        out = dict(self.counter.summary())
        out["rate_limited_frames"] = self.rate_limited_frames
        out["duration_s"] = round(self.duration_s, 3)
        out["rate_hz"] = round(self.counter.frames / self.duration_s, 2) if self.duration_s > 0 else 0.0
        return out


def run_live(
    frames: Iterable[Frame],
    period_s: Callable[[], float],
    mapper: SequenceMapper,
    sink: JointSink,
    q_start_rad: np.ndarray,
    limits: MotionLimits = YUMI_LIMITS,
    on_frame: Callable[[Frame, np.ndarray], None] | None = None,
    keep_commands: bool = False,
) -> LiveResult:
    """Run the loop until the source ends. ``period_s()`` gives the source's frame time (a stream knows it
    only after its header). ``on_frame`` sees each frame and its command (progress bars, recording)."""
    counter = DeadlineCounter()
    limiter: OnlineLimiter | None = None
    commands: list[np.ndarray] = []
    t0 = None
    for frame in frames:
        period = period_s()
        if t0 is None:
            t0 = frame.received_s
        if limiter is None:
            limiter = OnlineLimiter(q_start_rad, period, limits)
        step = mapper.step(frame.p_m, period)
        q_cmd = limiter.step(step.q_rad if step is not None else limiter.q_rad)
        sink.send(q_cmd)
        counter.observe(frame, time.perf_counter(), period)
        if keep_commands:
            commands.append(q_cmd)
        if on_frame is not None:
            on_frame(frame, q_cmd)
    duration = 0.0 if t0 is None else time.perf_counter() - t0
    return LiveResult(counter, mapper.rate_limited, duration, commands)
