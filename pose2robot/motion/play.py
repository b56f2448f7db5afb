"""Play a reference trajectory on the robot (``pose2robot play``) and time it on the real (or emulated) robot.

The robot is either the YuMi behind its PLC (``live.PlcSink``: ``PlcClient.send_toward``) or an InMoov /
NAO behind its robot PC (``live.LinkSink``: the line protocol's ``SET``/``ACK``); both check every target
against the robot's limits before sending and wait for its acknowledgement.

The robot is first brought to the trajectory's start by the online limiter (jerk-limited within the robot's
limits, no jump), then one reference sample is sent per cycle ``dt_s`` on an absolute schedule; a sample sent
more than a cycle late is counted in ``late_cycles`` (a missed deadline). The execution time on the robot is
from the first sample until the read-back is within ``arrive_tol_rad`` of the end.
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from pose2robot.errors import InvalidInput, Pose2RobotError
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits
from pose2robot.motion.online import OnlineLimiter
from pose2robot.sequences.pacing import Pacer


class RobotSink(Protocol):
    """A connected robot: ``send`` (checked, acknowledged), the read-back, and the error of a failed play; a
    sink that sends far commands step-limited counts them in ``step_limited`` (reported when present)."""

    def send(self, q_rad: np.ndarray) -> None: ...

    def q_actual_rad(self) -> np.ndarray: ...

    def timeout_error(self, message: str) -> Pose2RobotError: ...


#: Time allowed to bring the robot to the trajectory's start.
START_TIMEOUT_S = 30.0


def play_reference(
    sink: RobotSink,
    q_ref: np.ndarray,
    dt_s: float,
    arrive_tol_rad: float = 0.01,
    limits: MotionLimits = YUMI_LIMITS,
) -> dict[str, float]:
    """Play ``q_ref`` (K, n) on the robot behind ``sink`` (module doc); ``limits`` are the robot's."""
    q_ref = np.asarray(q_ref, dtype=float)
    if q_ref.ndim != 2 or q_ref.shape[1] != limits.n_joints or len(q_ref) < 1:
        raise InvalidInput(f"a {limits.robot} reference must be (K, {limits.n_joints}) rad, got {q_ref.shape}")
    bad = sorted({int(j) for row in q_ref for j in limits.violations(row)})
    if bad:  # nothing is sent: the clients would refuse the first such sample mid-way
        names = [limits.joint_names[j] for j in bad[:5]]
        raise InvalidInput(f"the reference leaves the {limits.robot} joint limits at {names}; nothing was sent")
    limiter = OnlineLimiter(sink.q_actual_rad(), dt_s, limits)
    deadline = time.monotonic() + START_TIMEOUT_S
    # the limiter stays MARGIN_RAD inside the range; a start closer to a limit is reached by the first sample
    start = limiter.clip_target(q_ref[0])
    while np.max(np.abs(limiter.q_rad - start)) > 1e-4:
        sink.send(limiter.step(q_ref[0]))
        time.sleep(dt_s)
        if time.monotonic() > deadline:
            raise sink.timeout_error(
                f"could not bring the robot to the trajectory start within {START_TIMEOUT_S:.0f} s"
            )
    for _ in range(50):  # settle at the start
        if np.max(np.abs(sink.q_actual_rad() - q_ref[0])) <= arrive_tol_rad:
            break
        time.sleep(dt_s)
    t0 = time.perf_counter()
    pacer = Pacer(len(q_ref), dt_s)
    for k in pacer:
        sink.send(q_ref[k])
    late = pacer.late
    while True:
        err = float(np.max(np.abs(sink.q_actual_rad() - q_ref[-1])))
        if err <= arrive_tol_rad or time.perf_counter() - t0 > len(q_ref) * dt_s + 10.0:
            break
        time.sleep(0.002)
    return {"execution_time_s": round(time.perf_counter() - t0, 4), "final_error_rad": err, "late_cycles": late,
            "planned_s": round(len(q_ref) * dt_s, 4),
            "step_limited": int(getattr(sink, "step_limited", 0))}  # fmt: skip
