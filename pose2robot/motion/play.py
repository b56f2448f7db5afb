"""Play a reference trajectory on the PLC (``pose2robot play``) and time it on the real (or emulated) robot.

The robot is first brought to the trajectory's start by the online limiter (jerk-limited, no jump), then
one reference sample is sent per cycle ``dt_s`` on an absolute schedule through ``PlcClient.send_targets``
(checked, acknowledged); a sample sent more than a cycle late is counted in ``late_cycles``. The execution
time on the robot is from the first sample until the read-back is within ``arrive_tol_rad`` of the end.
"""

from __future__ import annotations

import time

import numpy as np

from pose2robot.errors import PlcError, PlcErrorKind
from pose2robot.motion.online import OnlineLimiter
from pose2robot.sequences.pacing import Pacer


def play_reference(client, q_ref: np.ndarray, dt_s: float, arrive_tol_rad: float = 0.01) -> dict[str, float]:  # noqa: ANN001
    q_ref = np.asarray(q_ref, dtype=float)
    limiter = OnlineLimiter(client.read_feedback().q_actual_rad, dt_s)
    deadline = time.monotonic() + 30.0
    while np.max(np.abs(limiter.q_rad - q_ref[0])) > 1e-4:
        client.send_targets(limiter.step(q_ref[0]))
        time.sleep(dt_s)
        if time.monotonic() > deadline:
            raise PlcError(
                PlcErrorKind.TIMEOUT, client.address, "could not bring the robot to the trajectory start within 30 s"
            )
    for _ in range(50):  # settle at the start
        if np.max(np.abs(client.read_feedback().q_actual_rad - q_ref[0])) <= arrive_tol_rad:
            break
        time.sleep(dt_s)
    t0 = time.perf_counter()
    pacer = Pacer(len(q_ref), dt_s)
    for k in pacer:
        client.send_targets(q_ref[k])
    late = pacer.late
    while True:
        err = float(np.max(np.abs(client.read_feedback().q_actual_rad - q_ref[-1])))
        if err <= arrive_tol_rad or time.perf_counter() - t0 > len(q_ref) * dt_s + 10.0:
            break
        time.sleep(0.002)
    return {"execution_time_s": round(time.perf_counter() - t0, 4), "final_error_rad": err, "late_cycles": late,
            "planned_s": round(len(q_ref) * dt_s, 4)}  # fmt: skip
