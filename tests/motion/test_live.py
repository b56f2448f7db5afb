"""Live loop accounting and the temporal pipeline's guarantees."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pose2robot.errors import InvalidInput, PlcError, PlcErrorKind
from pose2robot.motion.limits import YUMI_LIMITS
from pose2robot.motion.live import DeadlineCounter, NullSink, run_live, run_live_pipelined
from pose2robot.motion.online import OnlineLimiter
from pose2robot.sequences.frames import Frame
from pose2robot.sequences.temporal import SequenceMapper, TemporalConfig
from pose2robot.twins.yumi.joints import MAX_SPEED_RAD_S


def test_missed_deadline_counter() -> None:
    c = DeadlineCounter()
    period = 0.01
    assert not c.observe(Frame(0, 0.0, None, 1.000), 1.005, period)
    assert c.observe(Frame(1, 0.01, None, 1.010), 1.030, period)  # 20 ms > 10 ms period
    assert not c.observe(Frame(4, 0.04, None, 1.040), 1.041, period)  # frames 2, 3 never came
    assert (c.frames, c.missed, c.lost) == (3, 1, 2)
    s = c.summary()
    assert s["missed_deadlines"] == 1 and s["lost_frames"] == 2 and s["latency_ms_max"] == 20.0


class _Slow:
    """A sink slower than the frame period: every frame misses its deadline and is still delivered."""

    def __init__(self) -> None:
        self.sent = 0

    def send(self, q: np.ndarray) -> None:
        import time

        time.sleep(0.003)
        self.sent += 1


def test_run_live_counts_every_frame_and_misses() -> None:
    frames = [Frame(k, k * 0.001, None, 0.0) for k in range(5)]
    frames = [Frame(f.index, f.t_s, None, __import__("time").perf_counter()) for f in frames]
    sink = _Slow()
    mapper = SequenceMapper(lambda p, seed: np.zeros(14), TemporalConfig(filter=None))
    result = run_live(frames, lambda: 0.001, mapper, sink, np.zeros(14))
    assert sink.sent == 5 and result.counter.frames == 5 and result.counter.missed >= 4


def test_rate_limit_and_warm_start_seed() -> None:
    seeds = []

    def mapping(p: np.ndarray, seed: np.ndarray | None) -> np.ndarray:
        seeds.append(seed)
        q = np.zeros(14)
        q[0] = p[0, 0]
        return q

    m = SequenceMapper(mapping, TemporalConfig(filter=None))
    dt = 0.01
    p = np.zeros((15, 3))
    outs = []
    for x in (0.0, 2.0, 2.0, -2.0):
        p[0, 0] = x
        outs.append(m.step(p.copy(), dt).q_rad)
    steps = np.abs(np.diff(np.array(outs), axis=0))
    assert np.all(steps <= MAX_SPEED_RAD_S * dt + 1e-12)
    assert seeds[0] is None and seeds[1][0] == 0.0 and seeds[3][0] == 2.0
    assert m.rate_limited == 3


def test_online_limiter_keeps_limits() -> None:
    rng = np.random.default_rng(3)
    dt = 0.008
    lim = OnlineLimiter(np.zeros(14), dt)
    q = [np.zeros(14)]
    target = np.zeros(14)
    for k in range(400):
        if k % 40 == 0:
            target = rng.uniform(YUMI_LIMITS.lower_rad, YUMI_LIMITS.upper_rad)
        q.append(lim.step(target))
    q = np.array(q)
    v = np.diff(q, axis=0) / dt
    assert np.all(q >= YUMI_LIMITS.lower_rad) and np.all(q <= YUMI_LIMITS.upper_rad)
    assert np.all(np.abs(v) <= YUMI_LIMITS.v_max_rad_s * 1.001)
    assert lim.position_clips == 0


def test_null_sink_keeps_commands() -> None:
    s = NullSink()
    s.send(np.ones(14))
    assert len(s.commands) == 1


class _Gate:
    """A sink that blocks until released: frames published meanwhile are superseded by the newest."""

    def __init__(self) -> None:
        import threading

        self.release = threading.Event()
        self.sent: list[float] = []

    def send(self, q: np.ndarray) -> None:
        self.release.wait(5.0)
        self.sent.append(float(q[0]))


def _source(n: int):  # noqa: ANN202
    import time

    for k in range(n):
        yield Frame(k, k * 0.01, np.full((15, 3), float(k)), time.perf_counter())


def _counting_mapper() -> SequenceMapper:
    def mapping(p: np.ndarray, seed: np.ndarray | None) -> np.ndarray:
        q = np.zeros(14)
        q[0] = 1e-3 * p[0, 0]
        return q

    return SequenceMapper(mapping, TemporalConfig(filter=None))


def test_pipelined_accounts_for_every_frame_and_counts_superseded() -> None:
    sink = _Gate()

    # the first send blocks until all 20 frames are mapped; then only the newest is left to send
    def on_frame(frame: Frame, _q: np.ndarray) -> None:
        if frame.index == 19:
            sink.release.set()

    result = run_live_pipelined(
        _source(20), lambda: 0.01, _counting_mapper(), sink, np.zeros(14), on_frame=on_frame, keep_commands=True
    )
    c = result.counter
    assert c.frames == 20 and c.lost == 0 and len(c.latencies_s) == 20
    assert len(sink.sent) in (1, 2) and c.superseded == 20 - len(sink.sent)  # the first picked, then the newest
    assert sink.sent[-1] == result.q_commands_rad[-1][0]  # the newest command is always delivered


def test_pipelined_counts_lost_frames_and_passes_errors() -> None:
    frames = [Frame(k, 0.0, None, 0.0) for k in (0, 1, 4)]
    result = run_live_pipelined(frames, lambda: 0.01, _counting_mapper(), NullSink(), np.zeros(14))
    assert (result.counter.frames, result.counter.lost) == (3, 2)

    class _Broken:
        def send(self, q: np.ndarray) -> None:
            raise PlcError(PlcErrorKind.UNREACHABLE, "127.0.0.1:1", "PLC gone")

    with pytest.raises(PlcError, match="PLC gone"):
        run_live_pipelined(_source(50), lambda: 0.01, _counting_mapper(), _Broken(), np.zeros(14))

    def failing():  # noqa: ANN202
        yield Frame(0, 0.0, None, 0.0)
        raise InvalidInput("bad line 7")

    with pytest.raises(InvalidInput, match="bad line 7"):
        run_live_pipelined(failing(), lambda: 0.01, _counting_mapper(), NullSink(), np.zeros(14))


def test_online_limiter_reaches_a_far_start_pose() -> None:
    """From the zero pose to a trajectory start far away (both arms raised): Ruckig 0.19 fails to
    synchronise the axes on the way with dt = 4 ms; the limiter plans those cycles per axis and arrives."""
    target = np.array([-1.9969685, -1.90713, 0.7298039, -1.2035149, 0, 0, 0,
                       2.0275284, -1.9060227, -0.8181698, -1.2005522, 0, 0, 0])  # fmt: skip
    dt = 0.004
    lim = OnlineLimiter(np.zeros(14), dt)
    q = [lim.q_rad]
    for _ in range(2000):
        q.append(lim.step(target))
        if np.max(np.abs(q[-1] - target)) < 1e-4:
            break
    q = np.array(q)
    assert np.max(np.abs(q[-1] - target)) < 1e-4
    assert np.all(np.abs(np.diff(q, axis=0)) / dt <= YUMI_LIMITS.v_max_rad_s * 1.001)
    assert np.all(q >= YUMI_LIMITS.lower_rad) and np.all(q <= YUMI_LIMITS.upper_rad)


def test_plc_sink_sends_a_command_beyond_the_step_limit_toward_it_and_counts_it() -> None:
    """After the PLC's watchdog held the robot through a stall of the stream, the stream's next command can be
    far from the held robot: it goes out step-limited toward it (never refused, never a jump), counted."""
    from pose2robot.motion.live import PlcSink
    from pose2robot.plc.client import PlcClient
    from pose2robot.plc.emulator import PlcEmulator

    with PlcEmulator(port=0) as sim, PlcClient("127.0.0.1", sim.port) as client:
        sink = PlcSink(client)
        far = np.zeros(14)
        far[0] = 2.5 * float(client.safety.step_limit_rad[0])
        sink.send(far)
        assert sink.step_limited == 1 and sim.logic.fault_code == 0
        assert 0 < sim.logic.accepted[-1].q_target_rad[0] < far[0]
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:  # the following commands catch up as the robot moves
            if np.max(np.abs(sink.q_actual_rad() - far)) < 0.9 * float(client.safety.step_limit_rad[0]):
                break
            sink.send(far)
            time.sleep(0.01)
        sink.send(far)
        assert sim.logic.accepted[-1].q_target_rad[0] == pytest.approx(far[0], abs=1e-6)
