"""Record a demonstration from any frame source: frames -> SequenceMapper -> OnlineLimiter -> samples.

What is recorded is what the robot is commanded during teaching (paper 002 records the virtual robot's
joints, not the person's): the mapped, filtered, rate-limited joints after the jerk-limited online stage,
one sample per frame, at the frame's own time. ``start_s``/``end_s`` cut a window of the source's time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.motion.demo import Demonstration
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits
from pose2robot.motion.online import OnlineLimiter
from pose2robot.sequences.frames import Frame
from pose2robot.sequences.temporal import SequenceMapper


def record(
    frames: Iterable[Frame],
    frame_time_s: Callable[[], float],
    mapper: SequenceMapper,
    *,
    source: str = "",
    start_s: float = 0.0,
    end_s: float | None = None,
    limits: MotionLimits = YUMI_LIMITS,
    on_frame: Callable[[Frame], None] | None = None,
) -> Demonstration:
    """Samples ``(t, q)`` for frames with ``start_s <= t <= end_s``; frames before ``start_s`` still run
    through the temporal state (the motion is warmed up, not started cold at the window). ``limits`` are the
    robot's (``limits.motion_limits(robot)``, scaled to the teaching speed); ``mapper`` must map onto the same
    robot; the demonstration names it."""
    ts: list[float] = []
    qs: list[np.ndarray] = []
    limiter: OnlineLimiter | None = None
    for frame in frames:
        if end_s is not None and frame.t_s > end_s:
            break
        dt = frame_time_s()
        step = mapper.step(frame.p_m, dt)
        if on_frame is not None:
            on_frame(frame)
        if step is None:
            continue
        if limiter is None:
            # the taught motion starts where the limiter may go (MARGIN_RAD inside the range): a demonstration
            # resting on a limit gives a time function that overshoots it (InMoov's and NAO's mapped poses
            # often sit on a limit); a first pose further inside starts exactly there
            limiter = OnlineLimiter(step.q_rad, dt, limits)
            limiter = OnlineLimiter(limiter.clip_target(step.q_rad), dt, limits)
        q = limiter.step(step.q_rad)
        if frame.t_s >= start_s:
            ts.append(frame.t_s)
            qs.append(q)
    if len(ts) < 2:
        raise InvalidInput(f"the source gave {len(ts)} frame(s) with a person in [{start_s}, {end_s}] s; need >= 2")
    return Demonstration(np.array(ts), np.array(qs), source, limits.robot)
