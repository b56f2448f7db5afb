"""The live loop: frames -> SequenceMapper -> OnlineLimiter -> a sink (the robot's controller: YuMi's PLC,
InMoov's / NAO's robot PC), with deadline accounting.

Per frame k, received at ``r_k`` (``Frame.received_s``), the deadline is ``r_k + period`` (the source's
frame time): the next frame is due then. ``latency = done - r_k``; a frame done after its deadline is counted
in ``missed``. Frames the source never delivered (gaps in its counter) are counted in ``lost``.

Two loops, same accounting:

* :func:`run_live` (serial): receive, map, limit, send and wait for the ack, one frame after the other; the
  frame is done when the sink returns. Every frame's command is sent.
* :func:`run_live_pipelined` (the live default): three threads. The *receiver* reads the source into a
  queue (never dropped; the queue grows if mapping falls behind, and the latency shows it); the *mapper*
  (calling thread) maps, filters and limits every frame in order (the temporal state sees every frame) and
  publishes its command as the newest; the *sender* sends the newest command and waits for the robot's ack.
  A command that was superseded by a newer one before the sender got to it is not sent: its frame is done
  when a command at least as new is acknowledged (the robot then has a target with that frame's motion)
  and it is counted in ``superseded``, never silently. Mapping overlaps the robot's round trip, and the
  interpreter's thread switch interval is lowered to 0.5 ms while it runs so a socket answer does not wait
  up to 5 ms (CPython's default) for the mapper to yield the interpreter lock.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pose2robot.errors import PlcError, PlcErrorKind, Pose2RobotError
from pose2robot.motion.limits import YUMI_LIMITS, MotionLimits
from pose2robot.motion.online import OnlineLimiter
from pose2robot.plc.motion import SendResult, cancel_check
from pose2robot.sequences.frames import Frame
from pose2robot.sequences.temporal import SequenceMapper


class JointSink(Protocol):
    """Where commands go: ``send(q (n,) rad)`` returns once delivered (the PLC / robot PC: acknowledged)."""

    def send(self, q_rad: np.ndarray) -> None: ...


class PlcSink:
    """A connected ``PlcClient`` as a sink (its ``send_toward``: checked, acknowledged; a command beyond the
    step limit from the actual position, after the PLC's watchdog held the robot through a stall of the
    stream, is sent step-limited toward it and counted in ``step_limited``: the following commands catch up)."""

    def __init__(self, client, timeout_s: float = 0.5) -> None:  # noqa: ANN001 - plc.client.PlcClient
        self.client, self.timeout_s = client, timeout_s
        self.step_limited = 0  #: commands sent step-limited toward the stream's target
        self.last: SendResult | None = None  #: the latest command's acknowledged read-back

    @property
    def address(self) -> str:
        return str(self.client.address)

    def send(self, q_rad: np.ndarray) -> None:
        self.last = self.client.send_toward(q_rad, timeout_s=self.timeout_s)
        self.step_limited += int(self.last.step_limited)

    def q_actual_rad(self) -> np.ndarray:
        return self.client.read_feedback().q_actual_rad

    def timeout_error(self, message: str) -> Pose2RobotError:
        return PlcError(PlcErrorKind.TIMEOUT, self.address, message)


class LinkSink:
    """A connected ``RobotLinkClient`` (InMoov's / NAO's robot PC, docs/robots.md) as a sink: every command
    is checked against the profile's limits before a byte is sent and waits for its ``ACK``. A command more
    than ``velocity_rad_s * max_step_s`` (the client's ``move_to`` look-ahead, 0.1 s) from the previous one
    (the pipelined loop sends only the newest command, so after a stall it can be several frames ahead) is
    sent step-limited instead, as ``move_to`` approaches a far target: clipped to at most that far from the
    read-back, counted in ``step_limited``; the following commands catch up. A robot PC without its own rate
    limit never gets a jump. ``idle()`` sends a heartbeat (PING) so the robot PC's watchdog stays fed while
    no frame comes (the pipelined loop's sender calls it every ``heartbeat_period_s`` it has nothing to send)."""

    def __init__(self, client, max_step_s: float | None = None) -> None:  # noqa: ANN001 - RobotLinkClient
        from pose2robot.robots.link.client import LOOKAHEAD_S

        self.client = client
        self.heartbeat_period_s = float(client.heartbeat_period_s)
        profile = client.profile
        self._max_step = np.asarray(profile.velocity_rad_s, dtype=float) * (
            LOOKAHEAD_S if max_step_s is None else max_step_s
        )
        self._last: np.ndarray | None = None
        self.step_limited = 0  #: commands sent clipped to the step limit around the read-back

    @property
    def address(self) -> str:
        return str(self.client.where)

    def send(self, q_rad: np.ndarray) -> None:
        q = np.asarray(q_rad, dtype=float)
        previous = self._last
        if previous is None or q.shape != previous.shape or np.any(np.abs(q - previous) > self._max_step):
            actual = self.q_actual_rad()
            if q.shape == actual.shape and np.any(np.abs(q - actual) > self._max_step):
                # between q and the read-back, both within the limits: so is the clipped target
                q = np.clip(q, actual - self._max_step, actual + self._max_step)
                self.step_limited += 1
        self.client.send_targets(q)  # limits checked before anything is sent, then acknowledged
        self._last = q.copy()

    def idle(self) -> None:
        self.client.heartbeat()

    def q_actual_rad(self) -> np.ndarray:
        return np.asarray(self.client.read_joints(), dtype=float)

    def timeout_error(self, message: str) -> Pose2RobotError:
        from pose2robot.robots.link.client import RobotLinkError

        return RobotLinkError(f"{self.address}: {message}")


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
    superseded: int = 0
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
            "superseded_frames": self.superseded,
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


class _End:
    """Receiver -> mapper: the source ended (``error`` set if it failed)."""

    def __init__(self, error: BaseException | None = None) -> None:
        self.error = error


#: Thread switch interval while the pipelined loop runs (CPython's default is 5 ms).
SWITCH_INTERVAL_S = 0.0005


def run_live_pipelined(
    frames: Iterable[Frame],
    period_s: Callable[[], float],
    mapper: SequenceMapper,
    sink: JointSink,
    q_start_rad: np.ndarray,
    limits: MotionLimits = YUMI_LIMITS,
    on_frame: Callable[[Frame, np.ndarray], None] | None = None,
    keep_commands: bool = False,
    stop: threading.Event | Callable[[], bool] | None = None,
    counter: DeadlineCounter | None = None,
) -> LiveResult:
    """:func:`run_live` as a receiver / mapper / sender pipeline (module doc). ``stop``: a
    ``threading.Event`` or a callable (as ``PlcClient.move_to``'s ``cancel``), the stop hook: once it is set
    (true) nothing more is sent (the sender checks it before every command) and the loop ends after the
    frame in hand; a receiver blocked on its source is woken by closing the source. ``counter``: pass one in
    to read the accounting while the loop runs (it is updated by the sender thread)."""
    stopped = cancel_check(stop)
    counter = counter if counter is not None else DeadlineCounter()
    frames_q: queue.Queue[Frame | _End] = queue.Queue()
    cond = threading.Condition()
    pending: deque[tuple[int, Frame, float]] = deque()  # mapped, not yet acknowledged: (n, frame, period)
    newest: list[tuple[int, np.ndarray] | None] = [None]
    finished = threading.Event()
    errors: list[BaseException] = []  # the sender's failure, if any
    commands: list[np.ndarray] = []

    def receive() -> None:
        try:
            for frame in frames:
                frames_q.put(frame)
                if stopped():
                    break
            frames_q.put(_End())
        except BaseException as exc:  # noqa: BLE001 - handed to the mapper thread, re-raised there
            frames_q.put(_End(exc))

    # a robot PC's heartbeat while no command is due (LinkSink); None: wait without one (the PLC's sink)
    idle: Callable[[], None] | None = getattr(sink, "idle", None)
    idle_period: float | None = getattr(sink, "heartbeat_period_s", None) if idle is not None else None

    def send() -> None:
        last = -1
        try:
            while True:
                beat = False
                with cond:
                    while (newest[0] is None or newest[0][0] == last) and not finished.is_set():
                        if not cond.wait(idle_period) and idle is not None and last >= 0:
                            beat = True
                            break
                    item = newest[0]
                    if not beat and (item is None or item[0] == last):
                        return
                if stopped():  # the stop hook: no command after it
                    return
                if beat and idle is not None:
                    idle()  # outside the lock: the mapper may publish meanwhile
                    continue
                assert item is not None
                n, q = item
                sink.send(q)
                done = time.perf_counter()
                with cond:
                    while pending and pending[0][0] <= n:
                        k, frame, period = pending.popleft()
                        counter.observe(frame, done, period)
                        counter.superseded += k < n
                last = n
        except BaseException as exc:  # noqa: BLE001 - handed to the mapper thread, re-raised there
            with cond:
                errors.append(exc)

    old_interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    receiver = threading.Thread(target=receive, name="live-receiver", daemon=True)
    sender = threading.Thread(target=send, name="live-sender", daemon=True)
    limiter: OnlineLimiter | None = None
    t0: float | None = None
    n = 0
    try:
        receiver.start()
        sender.start()
        while True:
            item = frames_q.get()
            if isinstance(item, _End):
                if item.error is not None:
                    raise item.error
                break
            if errors:
                raise errors[0]
            if stopped():
                break
            period = period_s()
            if t0 is None:
                t0 = item.received_s
            if limiter is None:
                limiter = OnlineLimiter(q_start_rad, period, limits)
            step = mapper.step(item.p_m, period)
            q_cmd = limiter.step(step.q_rad if step is not None else limiter.q_rad)
            with cond:
                pending.append((n, item, period))
                newest[0] = (n, q_cmd)
                cond.notify()
            n += 1
            if keep_commands:
                commands.append(q_cmd)
            if on_frame is not None:
                on_frame(item, q_cmd)
    finally:
        with cond:
            finished.set()
            cond.notify()
        sender.join()
        sys.setswitchinterval(old_interval)
    if errors:
        raise errors[0]
    duration = 0.0 if t0 is None else time.perf_counter() - t0
    return LiveResult(counter, mapper.rate_limited, duration, commands)
