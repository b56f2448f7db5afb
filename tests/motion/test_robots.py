"""Motion for the humanoid profiles (InMoov, NAO): stream to the robot-PC emulator, record -> fit -> optimise ->
play on loopback, the limits of every command, and a --robot that contradicts a file."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pose2robot.cli.main import main
from pose2robot.motion.demo import Demonstration, load_demonstration
from pose2robot.motion.limits import YUMI_LIMITS, motion_limits
from pose2robot.motion.live import LinkSink, NullSink, run_live, run_live_pipelined
from pose2robot.motion.robot_mapping import sequence_mapper
from pose2robot.robots import get_profile
from pose2robot.robots.link.emulator import RobotEmulator
from pose2robot.sequences.bvh_stream import BvhFileSource
from pose2robot.sequences.frames import Frame
from pose2robot.sequences.temporal import SequenceMapper

ROOT = Path(__file__).parents[2]
WAVE = ROOT / "examples" / "wave.bvh"
WALK = ROOT / "tests" / "data" / "bandai_style_walk.bvh"
HUMANOIDS = ("inmoov", "nao")


def _skeletons(path: Path) -> list[np.ndarray]:
    with BvhFileSource(path, realtime=False) as src:
        return [f.p_m for f in src if f.p_m is not None]


def _frames(skeletons: list[np.ndarray], dt: float, pause: tuple[int, float] | None = None) -> Iterator[Frame]:
    for k, p in enumerate(skeletons):
        if pause is not None and k == pause[0]:
            time.sleep(pause[1])
        yield Frame(k, k * dt, p, time.perf_counter())


def _assert_within_limits_and_rate(robot: str, q0: np.ndarray, commands: list[np.ndarray], dt: float) -> None:
    """Every command inside the position range; no joint moves more than v_max dt from one to the next."""
    limits = motion_limits(robot)
    q = np.array([q0, *commands])
    assert np.all(q >= limits.lower_rad) and np.all(q <= limits.upper_rad)
    steps = np.abs(np.diff(q, axis=0))
    assert np.all(steps <= limits.v_max_rad_s * dt * (1 + 1e-6) + 1e-12)


@pytest.mark.parametrize("robot", HUMANOIDS)
def test_stream_cli_to_the_robot_pc_emulator(robot: str, capsys: pytest.CaptureFixture[str]) -> None:
    """The real CLI: a BVH take streamed to the InMoov / NAO emulator on loopback, every SET acknowledged."""
    profile = get_profile(robot)
    n = len(_skeletons(WALK))
    with RobotEmulator(profile, port=0) as sim:
        code = main(["stream", "--bvh", str(WALK), "--robot", robot, "--robot-address", f"127.0.0.1:{sim.port}",
                     "--json", "--serial"])  # fmt: skip
        accepted, refused, fault = sim.accepted_sets, sim.refused_sets, sim.fault
        q_actual = sim.q_actual.copy()
    assert code == 0
    out = capsys.readouterr().out
    summary = json.loads(out[out.index("{") :])
    assert summary["robot"] == robot and summary["frames"] == n and summary["lost_frames"] == 0
    assert "missed_deadlines" in summary
    # serial: one acknowledged SET per frame, none refused, no watchdog fault; the link released it (STOP)
    assert (accepted, refused, fault) == (n, 0, "")
    assert not profile.limit_violations(q_actual)


@pytest.mark.parametrize("robot", HUMANOIDS)
def test_pipelined_stream_commands_stay_within_the_robots_limits(robot: str) -> None:
    """Library entry point, pipelined loop, the wave take: the commands the robot PC acknowledged are within
    the robot's range and move no joint more than v_max dt per frame; the robot's own velocity limits,
    not the YuMi's, are used."""
    profile = get_profile(robot)
    dt = 1 / 30
    skeletons = _skeletons(WAVE)
    with RobotEmulator(profile, port=0) as sim, profile.client("127.0.0.1", sim.port) as client:
        sink = LinkSink(client)
        q0 = sink.q_actual_rad()
        np.testing.assert_array_equal(q0, profile.home_rad)
        mapper = sequence_mapper(robot, q_initial_rad=q0)
        result = run_live_pipelined(
            _frames(skeletons, dt), lambda: dt, mapper, sink, q0, motion_limits(robot), keep_commands=True
        )
        refused = sim.refused_sets
    assert refused == 0 and result.counter.frames == len(skeletons)
    assert result.counter.missed >= 0 and result.counter.superseded >= 0
    _assert_within_limits_and_rate(robot, q0, result.q_commands_rad, dt)
    assert mapper.rate_limited > 0  # the wave is faster than InMoov's / NAO's limits allow somewhere


def test_link_sink_sends_a_jump_step_limited() -> None:
    """A command further from the previous one than the velocity limit x 0.1 s reaches the robot PC clipped to
    that far from the read-back (as move_to approaches a far target), counted; nearer ones pass unchanged."""
    profile = get_profile("inmoov")
    i = profile.joint_names.index("r_shoulder_lift_joint")
    with RobotEmulator(profile, port=0) as sim, profile.client("127.0.0.1", sim.port) as client:
        sink = LinkSink(client)
        q = np.array(profile.home_rad)
        q[i] += 0.09  # InMoov's shoulder: 1 rad/s x 0.1 s = 0.1 rad allowed
        sink.send(q)
        assert sim.q_target[i] == q[i] and sink.step_limited == 0
        q_far = q.copy()
        q_far[i] += 0.5
        sink.send(q_far)
        actual = np.array(client.read_joints())
        assert sink.step_limited == 1 and sim.refused_sets == 0
        assert abs(sim.q_target[i] - q[i]) <= 0.1 + 0.09 + 1e-9 and sim.q_target[i] < q_far[i]
        assert np.all(np.abs(sim.q_target - actual) <= 0.1 * np.asarray(profile.velocity_rad_s) + 0.02)


def test_pipelined_stream_feeds_the_watchdog_while_the_source_stalls() -> None:
    """The source pauses for longer than the robot PC's watchdog: the sender's heartbeat keeps it fed."""
    profile = get_profile("nao")
    dt = 1 / 30
    skeletons = _skeletons(WALK)
    with RobotEmulator(profile, port=0, watchdog_s=0.2) as sim:
        with profile.client("127.0.0.1", sim.port, heartbeat_period_s=0.05) as client:
            sink = LinkSink(client)
            q0 = sink.q_actual_rad()
            mapper = sequence_mapper("nao", q_initial_rad=q0)
            frames = _frames(skeletons, dt, pause=(5, 0.6))
            result = run_live_pipelined(frames, lambda: dt, mapper, sink, q0, motion_limits("nao"))
            fault = sim.fault
    assert fault == "" and result.counter.frames == len(skeletons)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    robot=st.sampled_from(HUMANOIDS),
    seed=st.integers(0, 2**32 - 1),
    noise_m=st.floats(0.0, 0.15),
    dt=st.sampled_from([1 / 120, 1 / 30]),
)
def test_property_output_never_exceeds_the_limits(robot: str, seed: int, noise_m: float, dt: float) -> None:
    """Any skeleton sequence (poses of two takes in random order, each held for 1-20 frames, with random
    jitter of up to 15 cm per joint: jumps between unrelated poses, long enough for the velocity limits to
    bind) gives commands within the robot's range and v_max dt per frame."""
    rng = np.random.default_rng(seed)
    base = _skeletons(WALK) + _skeletons(WAVE)[::10]
    skeletons: list[np.ndarray] = []
    while len(skeletons) < 120:
        pose = base[int(rng.integers(len(base)))]
        skeletons += [pose + rng.normal(scale=noise_m, size=(15, 3)) for _ in range(int(rng.integers(1, 21)))]
    q0 = np.array(get_profile(robot).home_rad)
    result = run_live(_frames(skeletons, dt), lambda: dt, sequence_mapper(robot, q_initial_rad=q0), NullSink(), q0,
                      motion_limits(robot), keep_commands=True)  # fmt: skip
    _assert_within_limits_and_rate(robot, q0, result.q_commands_rad, dt)


def test_yumi_sequence_mapper_is_the_one_used_before_profiles() -> None:
    a, b = SequenceMapper(), sequence_mapper("yumi")
    for k, p in enumerate(_skeletons(WALK)):
        sa, sb = a.step(p, 1 / 30), b.step(p, 1 / 30)
        assert sa is not None and sb is not None, k
        np.testing.assert_array_equal(sa.q_rad, sb.q_rad)
    assert motion_limits("yumi") is YUMI_LIMITS


def test_record_fit_optimise_play_inmoov_on_loopback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demo, tf, report = tmp_path / "demo.json", tmp_path / "tf.json", tmp_path / "report.json"
    assert main(["record", "--bvh", str(WAVE), "--fast", "--robot", "inmoov", "--end", "2", "--out", str(demo)]) == 0
    data = json.loads(demo.read_text())
    assert data["robot"] == "inmoov" and data["joint_names"] == list(get_profile("inmoov").joint_names)
    # fit / optimise / play take the robot from the files: no --robot needed
    assert main(["fit", str(demo), "--out", str(tf)]) == 0
    assert json.loads(tf.read_text())["robot"] == "inmoov"
    assert main(["optimise", str(tf), "--out", str(report), "--budget", "20", "--skip-a"]) == 0
    rep = json.loads(report.read_text())
    assert rep["robot"] == "inmoov" and rep["summary"]["ours"]["limit_hits"] == 0
    limits = motion_limits("inmoov")
    q_ref = np.array(rep["references"]["ours"]["q_rad"])
    assert q_ref.shape[1] == 28 and np.all(q_ref >= limits.lower_rad) and np.all(q_ref <= limits.upper_rad)
    capsys.readouterr()
    with RobotEmulator(get_profile("inmoov"), port=0) as sim:
        assert main(["play", str(report), "--robot", "inmoov", "--plc", f"127.0.0.1:{sim.port}"]) == 0
        q_end, refused, fault = sim.q_actual.copy(), sim.refused_sets, sim.fault
    out = capsys.readouterr().out
    played = json.loads(out[out.index("{") :])
    assert played["final_error_rad"] <= 0.01 and refused == 0 and fault == ""
    np.testing.assert_allclose(q_end, q_ref[-1], atol=0.01)


def _nao_demo(path: Path) -> None:
    profile = get_profile("nao")
    t = np.linspace(0.0, 2.0, 61)
    q = np.tile(np.array(profile.home_rad), (len(t), 1))
    q[:, profile.joint_names.index("RShoulderPitch")] -= 0.8 * 0.5 * (1 - np.cos(np.pi * t / 2.0))
    Demonstration(t, q, "test", "nao").save(path)


def test_a_contradicting_robot_is_refused_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demo, tf = tmp_path / "demo.json", tmp_path / "tf.json"
    _nao_demo(demo)
    assert load_demonstration(demo).robot == "nao"
    assert main(["fit", str(demo), "--robot", "inmoov", "--out", str(tf)]) == 2
    err = capsys.readouterr().err
    assert "is for the nao (25 joints), not the inmoov" in err and "--robot nao" in err and "Traceback" not in err
    assert not tf.exists()
    assert main(["fit", str(demo), "--out", str(tf)]) == 0
    assert main(["optimise", str(tf), "--robot", "yumi", "--out", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "time function" in err and "not the yumi" in err and "Traceback" not in err
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"robot": "nao", "dt_s": 0.004, "references": {"ours": {"q_rad": [[0.0] * 25]}}}))
    assert main(["play", str(report), "--robot", "inmoov", "--plc", "127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert "not the inmoov" in err and "Traceback" not in err


def test_yumi_files_without_a_robot_still_load_and_yumi_mapping_options_are_refused_elsewhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t = np.linspace(0.0, 1.0, 11)
    data = Demonstration(t, np.zeros((11, 14))).to_json()
    del data["robot"]  # written before robots had profiles
    (tmp_path / "old.json").write_text(json.dumps(data))
    assert load_demonstration(tmp_path / "old.json").robot == "yumi"
    with pytest.raises(Exception, match="not the nao"):
        load_demonstration(tmp_path / "old.json", robot="nao")
    assert main(["stream", "--bvh", str(WALK), "--robot", "nao", "--mapping", "euler"]) == 2
    err = capsys.readouterr().err
    assert "--mapping chooses the YuMi's mapping" in err and "Traceback" not in err
