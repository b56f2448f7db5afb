"""PlcClient against the emulator on loopback: delivery, far moves, and every fault path of the issue."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from pose2robot.errors import InvalidInput, JointLimitError, MotionCancelled, PlcError, PlcErrorKind
from pose2robot.plc.client import PlcClient
from pose2robot.plc.codec import decode_command
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.plc.registers import CommandBits, FaultCode, PlcState, RegisterMap
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD, YumiJoint

from .helpers import FAST_WATCHDOG, frame, wait_until


def hr_words(raw, sim) -> list[int]:
    return raw.read_holding_registers(sim.map.hr_base, count=32, device_id=sim.map.unit_id).registers


def test_send_targets_delivers_and_reads_back(plc, sim, raw):
    q = np.deg2rad(np.linspace(-10, 10, 14))
    result = plc.send_targets(q)
    assert result.ack_seq == result.cmd_seq >= 1 and result.state in (PlcState.IN_MOTION, PlcState.AT_TARGET)
    assert 0 < result.round_trip_s < 0.5
    rx = decode_command(hr_words(raw, sim))  # what the PLC holds is our frame, CRC valid
    assert rx.crc_ok and rx.command.cmd_seq == result.cmd_seq
    np.testing.assert_array_equal(rx.command.q_target_rad, np.float32(q))
    np.testing.assert_array_equal(sim.logic.accepted[-1].q_target_rad, np.float32(q))


def test_move_to_far_pose_streams_step_limited_commands_at_max_speed(plc, sim):
    q = np.zeros(14)
    q[YumiJoint.J1_L], q[YumiJoint.J4_R] = np.deg2rad(120), np.deg2rad(-200)
    t0 = time.monotonic()
    result = plc.move_to(q)
    elapsed = time.monotonic() - t0
    fastest = max(np.deg2rad(120) / MAX_SPEED_RAD_S[YumiJoint.J1_L], np.deg2rad(200) / MAX_SPEED_RAD_S[YumiJoint.J4_R])
    assert result.state == PlcState.AT_TARGET and sim.logic.fault_code == 0
    np.testing.assert_allclose(result.q_actual_rad, q, atol=sim.logic.safety.at_target_tol_rad)
    assert fastest <= elapsed < fastest + 1.0  # not faster than ABB's axis speeds, not much slower
    assert len(sim.logic.accepted) > 4  # split into several commands, none rejected by the PLC's step check


def test_send_toward_sends_a_far_stream_target_step_limited_and_a_near_one_exactly(plc, sim):
    step = plc.safety.step_limit_rad
    far = np.zeros(14)
    far[YumiJoint.J1_L], far[YumiJoint.J2_R] = 3.0 * step[YumiJoint.J1_L], -1.5 * step[YumiJoint.J2_R]
    with pytest.raises(JointLimitError):  # a single command never jumps beyond the step limit ...
        plc.send_targets(far)
    result = plc.send_toward(far)  # ... a stream's command is sent toward it instead
    sent = result.q_target_rad
    assert result.step_limited
    np.testing.assert_allclose(np.max(np.abs(sent) / step), 0.9)  # the largest axis step: 0.9 x its limit
    np.testing.assert_allclose(sent / np.linalg.norm(sent), far / np.linalg.norm(far))  # on the line to it
    np.testing.assert_array_equal(sim.logic.accepted[-1].q_target_rad, np.float32(sent))
    assert sim.logic.fault_code == 0
    near = plc.read_feedback().q_actual_rad + 0.01  # well within the step limit of where the robot is
    exact = plc.send_toward(near)
    assert not exact.step_limited
    np.testing.assert_allclose(exact.q_target_rad, near, atol=1e-6)  # float32 on the wire
    outside = np.zeros(14)
    outside[YumiJoint.J1_L] = UPPER_RAD[YumiJoint.J1_L] + 0.1
    writes = sim.writes
    with pytest.raises(JointLimitError):  # the target itself must be inside ABB's range: nothing written
        plc.send_toward(outside)
    assert sim.writes == writes


def test_nan_and_out_of_limit_never_leave_the_pc(plc, sim, raw):
    plc.send_targets(np.zeros(14))
    before, writes = hr_words(raw, sim), sim.writes
    q_nan = np.zeros(14)
    q_nan[YumiJoint.J3_R] = math.nan
    with pytest.raises(InvalidInput, match="yumi_joint_3_r") as nan:
        plc.send_targets(q_nan)
    assert not isinstance(nan.value, JointLimitError)  # non-finite is malformed, not out of range
    with pytest.raises(JointLimitError) as outside:
        plc.move_to(np.where(np.arange(14) == YumiJoint.J5_L, UPPER_RAD + 0.1, 0.0))
    e = outside.value
    assert (e.joint, e.quantity, e.unit) == ("yumi_joint_5_l", "angle", "rad")
    assert e.value == pytest.approx(UPPER_RAD[YumiJoint.J5_L] + 0.1, abs=1e-6)
    assert (e.lower, e.upper) == (LOWER_RAD[YumiJoint.J5_L], UPPER_RAD[YumiJoint.J5_L]) and len(e.violations) == 1
    with pytest.raises(JointLimitError) as step:
        plc.send_targets(np.full(14, np.deg2rad(40)))  # in range, but too far for one command
    e = step.value
    assert (e.joint, e.quantity) == ("yumi_joint_1_l", "step") and e.value == pytest.approx(np.deg2rad(40))
    assert (e.lower, e.upper) == pytest.approx((-np.deg2rad(30), np.deg2rad(30)))  # actual 0 ± the step limit
    with pytest.raises(InvalidInput, match="14 joint targets"):
        plc.send_targets(np.zeros(7))
    assert sim.writes == writes and hr_words(raw, sim) == before


def test_ack_never_arrives(plc, sim):
    sim.injection.ack_delay_s = math.inf
    t0 = time.monotonic()
    with pytest.raises(PlcError) as e:
        plc.send_targets(np.full(14, 0.01), timeout_s=0.3)
    assert (e.value.kind, e.value.address) == (PlcErrorKind.NO_ACK, f"127.0.0.1:{sim.port}")
    assert time.monotonic() - t0 < 1.0
    assert sim.logic.fault_code == 0 and not sim.logic.accepted  # the heartbeat frames kept it out of hold


def test_late_ack_within_timeout_is_delivered(plc, sim):
    sim.injection.ack_delay_s = 0.15  # longer than the heartbeat period: keep-alive frames must not re-trigger
    result = plc.send_targets(np.full(14, 0.01), timeout_s=1.0)
    assert result.ack_seq == result.cmd_seq and result.round_trip_s >= 0.15


def test_connection_dropped_reconnects_with_fresh_seq(plc, sim):
    first = plc.send_targets(np.full(14, 0.01))
    sim.drop_connections()
    assert wait_until(lambda: sim.connection_count() == 0)
    second = plc.send_targets(np.full(14, 0.02))
    assert second.reconnects == 1 and second.cmd_seq != first.cmd_seq and second.ack_seq == second.cmd_seq
    assert [c.cmd_seq for c in sim.logic.accepted] == [first.cmd_seq, second.cmd_seq]


def test_emulator_killed_mid_stream_and_restarted():
    sim = PlcEmulator(port=0).start()
    port, sent, results = sim.port, [], []
    plc = PlcClient("127.0.0.1", port, reconnect_timeout_s=3.0)
    plc.connect()
    restarted: list[PlcEmulator] = []

    def kill_and_restart():
        sim.stop()
        time.sleep(0.2)
        restarted.append(PlcEmulator(port=port).start())

    try:
        for k in range(60):
            if k == 20:
                threading.Thread(target=kill_and_restart).start()
            q = np.full(14, 0.001 * k)
            sent.append(q)
            results.append(plc.send_targets(q, timeout_s=0.5))
            time.sleep(0.005)
        assert sum(r.reconnects for r in results) >= 1
        new = restarted[0]
        first_on_new = new.logic.accepted[0]
        k_first = next(k for k, r in enumerate(results) if r.reconnects)
        # the first command the restarted PLC latched is the target being sent then, not an older frame
        np.testing.assert_array_equal(first_on_new.q_target_rad, np.float32(sent[k_first]))
        assert [c.cmd_seq for c in new.logic.accepted][:3] == [1, 2, 3]  # fresh for the new PLC
        np.testing.assert_allclose(results[-1].q_actual_rad, sent[-1], atol=1e-3)
    finally:
        plc.close()
        for s in restarted:
            s.stop()


def test_stalled_pc_heartbeat_holds_then_faults_and_needs_reset():
    with PlcEmulator(port=0, safety=FAST_WATCHDOG, speed_scale=0.1) as sim:
        with PlcClient("127.0.0.1", sim.port, safety=FAST_WATCHDOG) as plc:
            target = np.full(14, np.deg2rad(20))  # 20° at 18°/s: still moving when the PC goes quiet
            plc.send_targets(target)
            time.sleep(FAST_WATCHDOG.watchdog_hold_s + 0.05)  # the PC "hangs"
            a = plc.read_feedback()
            time.sleep(0.03)
            b = plc.read_feedback()
            assert a.state == b.state == PlcState.HOLDING
            np.testing.assert_array_equal(a.q_actual_rad, b.q_actual_rad)  # holding
            time.sleep(FAST_WATCHDOG.watchdog_fault_s)
            with pytest.raises(PlcError) as e:
                plc.send_targets(b.q_actual_rad)
            assert (e.value.kind, e.value.fault_code) == (PlcErrorKind.FAULTED, FaultCode.WATCHDOG_TIMEOUT)
            assert sim.logic.fault_code == FaultCode.WATCHDOG_TIMEOUT
            fb = plc.reset()
            assert fb.fault_code == 0 and fb.state == PlcState.IDLE
            np.testing.assert_array_equal(fb.q_actual_rad, b.q_actual_rad)  # no stale target resumed
            result = plc.send_targets(b.q_actual_rad + 0.01)
            assert result.ack_seq == result.cmd_seq


def test_corrupted_crc_is_rejected_by_the_plc(plc, sim, raw):
    plc.send_targets(np.zeros(14))
    words = frame(np.full(14, 0.2), 999, hb=999)
    words[31] ^= 0x8000
    assert not raw.write_registers(0, words, device_id=1).isError()
    assert wait_until(lambda: sim.logic.fault_code == FaultCode.BAD_CRC)
    with pytest.raises(PlcError) as e:
        plc.send_targets(np.full(14, 0.01))
    assert (e.value.kind, e.value.fault_code, e.value.fault_joint) == (PlcErrorKind.FAULTED, FaultCode.BAD_CRC, None)
    time.sleep(0.05)
    np.testing.assert_array_equal(sim.q_actual_rad(), np.zeros(14))  # nothing moved


@pytest.mark.parametrize(
    "joint, value, code",
    [
        (YumiJoint.J1_R, math.inf, FaultCode.NON_FINITE_TARGET),
        (YumiJoint.J3_L, -3.0, FaultCode.TARGET_OUT_OF_LIMITS),
        (YumiJoint.J6_L, 1.0, FaultCode.STEP_TOO_LARGE),
    ],
)
def test_plc_rejects_unsafe_frames_that_bypass_the_client(sim, raw, joint, value, code):
    q = np.zeros(14)
    q[joint] = value
    raw.write_registers(0, frame(q, 5), device_id=1)
    assert wait_until(lambda: sim.logic.fault_code != 0)
    fb = sim.logic.feedback()
    assert (fb.fault_code, fb.fault_joint, fb.ack_seq) == (code, joint, 0)


def test_partial_writes_are_refused(sim, raw):
    assert raw.write_register(28, 5, device_id=1).isError()
    assert raw.write_registers(0, [0] * 31, device_id=1).isError()
    assert sim.writes == 0


def test_injected_rejection_is_reported(plc, sim):
    sim.injection.reject_code = FaultCode.ROBOT_FAULT
    with pytest.raises(PlcError) as e:
        plc.send_targets(np.zeros(14))
    assert (e.value.kind, e.value.fault_code) == (PlcErrorKind.FAULTED, FaultCode.ROBOT_FAULT)


def test_stalled_plc_heartbeat_is_detected(plc, sim):
    plc.send_targets(np.zeros(14))
    sim.injection.stall_heartbeat = True
    sim.injection.ack_delay_s = math.inf
    with pytest.raises(PlcError) as e:
        plc.send_targets(np.zeros(14), timeout_s=2.0)
    assert e.value.kind == PlcErrorKind.NOT_SCANNING


def test_wrong_unit_id(sim):
    with pytest.raises(PlcError, match="wrong unit id") as e:
        PlcClient("127.0.0.1", sim.port, register_map=RegisterMap(unit_id=7)).connect()
    assert e.value.kind == PlcErrorKind.REFUSED


def test_wrong_port_fails_fast(sim):
    t0 = time.monotonic()
    with pytest.raises(PlcError) as e:
        PlcClient("127.0.0.1", sim.port + 1 if sim.port < 65535 else 1, reconnect_timeout_s=0.3).connect()
    assert e.value.kind == PlcErrorKind.UNREACHABLE
    assert time.monotonic() - t0 < 1.0


def test_close_releases_so_the_watchdog_does_not_fault():
    with PlcEmulator(port=0, safety=FAST_WATCHDOG) as sim:
        with PlcClient("127.0.0.1", sim.port) as plc:
            plc.send_targets(np.full(14, 0.01))
        time.sleep(FAST_WATCHDOG.watchdog_fault_s + 0.1)
        fb = sim.logic.feedback()
        assert fb.fault_code == 0 and sim.logic.accepted[-1].bits == CommandBits(0)


def test_stop_is_a_controlled_stop_and_the_robot_holds():
    with PlcEmulator(port=0, safety=FAST_WATCHDOG, speed_scale=0.1) as sim:
        with PlcClient("127.0.0.1", sim.port, safety=FAST_WATCHDOG) as plc:
            plc.send_targets(np.full(14, np.deg2rad(20)))  # 20° at 18°/s: still moving when stopped
            assert wait_until(lambda: plc.read_feedback().state == PlcState.IN_MOTION)
            fb = plc.stop()
            assert fb.ack_seq == sim.logic.accepted[-1].cmd_seq and sim.logic.accepted[-1].bits == CommandBits.STOP
            assert sim.logic.target_rad is None  # the latched target is discarded
            time.sleep(0.05)
            held = plc.read_feedback()
            assert held.state == PlcState.IDLE and np.all(held.q_actual_rad < np.deg2rad(19))
            time.sleep(FAST_WATCHDOG.watchdog_fault_s + 0.1)  # no heartbeat: the stop disarmed the watchdog
            later = plc.read_feedback()
            assert later.fault_code == 0 and later.state == PlcState.IDLE
            np.testing.assert_array_equal(later.q_actual_rad, held.q_actual_rad)
            result = plc.send_targets(held.q_actual_rad + 0.01)  # a later send takes control again
            assert result.ack_seq == result.cmd_seq and sim.logic.accepted[-1].bits == CommandBits.ENABLE


def test_stop_on_a_faulted_plc_writes_nothing(plc, sim):
    sim.injection.reject_code = FaultCode.ROBOT_FAULT
    with pytest.raises(PlcError):
        plc.send_targets(np.zeros(14))
    writes = sim.writes
    fb = plc.stop()
    assert fb.state == PlcState.FAULTED and fb.fault_code == FaultCode.ROBOT_FAULT
    assert sim.writes == writes


def test_stop_returns_the_fault_that_stopped_the_robot_while_it_waited(plc, sim, raw):
    plc.send_targets(np.zeros(14))
    sim.injection.ack_delay_s = 0.3  # the stop waits for its ack ...
    answer = {}
    writes = sim.writes
    stopper = threading.Thread(target=lambda: answer.setdefault("fb", plc.stop(timeout_s=1.0)))
    stopper.start()
    # the STOP must be written before the corrupted frame: written after it (a late thread on a loaded
    # machine) and before the next scan, it would replace the corrupted words and never fault the PLC
    assert wait_until(lambda: sim.writes > writes)
    words = frame(np.zeros(14), 999, hb=999)
    words[31] ^= 0x8000  # ... and meanwhile a corrupted frame faults the PLC (the STOP is never acknowledged)
    assert not raw.write_registers(0, words, device_id=1).isError()
    stopper.join(timeout=3.0)
    assert not stopper.is_alive() and "fb" in answer  # no PlcError: the fault has stopped the robot
    assert answer["fb"].state == PlcState.FAULTED and answer["fb"].fault_code == FaultCode.BAD_CRC


def test_plc_restart_mid_move_is_a_link_fault_not_bad_input():
    """Issue 13 item 3: the restarted PLC's actual position made the next step look like bad input."""
    sim = PlcEmulator(port=0, speed_scale=0.5).start()
    port, restarted = sim.port, []
    q = np.zeros(14)
    q[YumiJoint.J1_L] = np.deg2rad(150)  # 150° at 90°/s: 1.7 s of streaming

    def restart_once_moving() -> None:
        wait_until(lambda: sim.q_actual_rad()[YumiJoint.J1_L] > np.deg2rad(45), timeout_s=10.0)
        sim.stop()
        restarted.append(PlcEmulator(port=port).start())  # a fresh PLC: ack_seq 0, robot reads 0°

    try:
        with PlcClient("127.0.0.1", port, reconnect_timeout_s=3.0) as plc:
            threading.Thread(target=restart_once_moving).start()
            with pytest.raises(PlcError) as e:
                plc.move_to(q)
        assert (e.value.kind, e.value.address) == (PlcErrorKind.STATE_CHANGED, f"127.0.0.1:{port}")
        assert e.value.exit_code == 4 and not isinstance(e.value, JointLimitError)
        assert wait_until(lambda: bool(restarted))
        assert not [c for c in restarted[0].logic.accepted if c.bits & CommandBits.ENABLE]  # nothing latched
    finally:
        sim.stop()
        for s in restarted:
            s.stop()


def test_a_slow_robot_gets_a_time_budget_from_its_speed_override():
    """Issue 13 item 7: the budget assumed full ABB speed (1.5 x 0.17 s + 1 s for 30° on axis 1)."""
    with PlcEmulator(port=0, speed_scale=0.1) as sim, PlcClient("127.0.0.1", sim.port) as plc:
        assert plc.read_feedback().speed_override == 100  # IR32: 10.0 %
        q = np.zeros(14)
        q[YumiJoint.J1_L] = np.deg2rad(30)  # 30° at 18°/s: 1.7 s, longer than the old 1.25 s budget
        result = plc.move_to(q)
        assert result.state == PlcState.AT_TARGET
        np.testing.assert_allclose(result.q_actual_rad, q, atol=sim.logic.safety.at_target_tol_rad)


def test_the_budget_follows_an_override_turned_down_mid_move():
    with PlcEmulator(port=0) as sim, PlcClient("127.0.0.1", sim.port) as plc:
        q = np.zeros(14)
        q[YumiJoint.J1_L] = np.deg2rad(60)  # budget at 100 %: 1.5 s; at 10 % from 15°: 3.5 s more
        threading.Thread(
            target=lambda: (
                wait_until(lambda: sim.q_actual_rad()[0] > np.deg2rad(15), timeout_s=10.0) and sim.set_speed_scale(0.1)
            )
        ).start()
        result = plc.move_to(q)
        assert result.state == PlcState.AT_TARGET and plc.last_feedback.speed_override == 100


def test_move_timeout_names_the_override():
    with PlcEmulator(port=0, speed_scale=0.1) as sim, PlcClient("127.0.0.1", sim.port) as plc:
        q = np.zeros(14)
        q[YumiJoint.J1_L] = np.deg2rad(30)
        with pytest.raises(PlcError, match="10.0 %") as e:
            plc.move_to(q, timeout_s=0.3)  # an explicit budget is kept as given
        assert e.value.kind == PlcErrorKind.TIMEOUT


@pytest.mark.parametrize("hook", ["event", "callable"])
def test_cancel_hook_stops_the_move_between_two_commands(hook):
    with PlcEmulator(port=0, speed_scale=0.2) as sim, PlcClient("127.0.0.1", sim.port) as plc:
        q = np.zeros(14)
        q[YumiJoint.J1_L] = np.deg2rad(90)  # 90° at 36°/s: 2.5 s
        event = threading.Event()
        cancel = event if hook == "event" else event.is_set
        threading.Thread(
            target=lambda: wait_until(lambda: sim.q_actual_rad()[0] > np.deg2rad(5), timeout_s=10.0) and event.set()
        ).start()
        with pytest.raises(MotionCancelled) as e:
            plc.move_to(q, cancel=cancel)
        assert e.value.cmd_seq >= 1 and sim.logic.accepted[-1].bits == CommandBits.STOP  # a controlled stop
        held = plc.read_feedback()
        assert held.state == PlcState.IDLE and np.deg2rad(5) < held.q_actual_rad[0] < np.deg2rad(60)


def test_a_replayed_frame_faults_the_plc_and_the_client_recovers_with_reset(plc, sim, raw):
    """Issue 13 item 1 through the client: the replay latches STALE_SEQ; reset() and sends still work, also
    after a reconnect that reads the replayed HR28 (the client continues after IR28's ack_seq then)."""
    plc.send_targets(np.full(14, 0.01))
    replay = hr_words(raw, sim)
    second = plc.send_targets(np.full(14, 0.02))
    assert not raw.write_registers(0, replay, device_id=1).isError()
    assert wait_until(lambda: sim.logic.fault_code == FaultCode.STALE_SEQ)
    assert sim.logic.ack_seq == second.cmd_seq and sim.logic.accepted[-1].cmd_seq == second.cmd_seq
    with pytest.raises(PlcError) as e:
        plc.send_targets(np.full(14, 0.03))
    assert (e.value.kind, e.value.fault_code) == (PlcErrorKind.FAULTED, FaultCode.STALE_SEQ)
    sim.drop_connections()
    assert wait_until(lambda: sim.connection_count() == 0)
    assert plc.reset().state == PlcState.IDLE
    result = plc.send_targets(np.full(14, 0.03))
    assert result.ack_seq == result.cmd_seq and sim.logic.fault_code == 0


def test_move_survives_a_dropped_connection_to_the_same_plc():
    """The client's own retry inside a move (fresh cmd_seq after HR28/IR28) stays in the PLC's window."""
    with PlcEmulator(port=0, speed_scale=0.5) as sim, PlcClient("127.0.0.1", sim.port) as plc:
        q = np.zeros(14)
        q[YumiJoint.J1_L] = np.deg2rad(90)  # 90° at 90°/s: 1 s of streaming
        threading.Thread(
            target=lambda: (
                wait_until(lambda: sim.q_actual_rad()[0] > np.deg2rad(30), timeout_s=10.0) and sim.drop_connections()
            )
        ).start()
        result = plc.move_to(q)
        assert result.state == PlcState.AT_TARGET and result.reconnects >= 1 and sim.logic.fault_code == 0
        seqs = [c.cmd_seq for c in sim.logic.accepted]
        assert all(b - a in (1, 2) for a, b in zip(seqs, seqs[1:], strict=False))  # never back, never far


def test_a_stop_from_another_pc_wins_over_a_running_move():
    """Found while pinning item 1: the mover's heartbeat re-write of its older cmd_seq was taken as a new
    command after another PC's STOP, and the robot moved on (1 of 30 runs before the fix; the race needs
    the re-write to fall right after the stop, so this test does not catch it every time). Now the
    window refuses that frame and the mover reads before it re-writes: the stop holds, the move ends."""
    with PlcEmulator(port=0, speed_scale=0.2) as sim, PlcClient("127.0.0.1", sim.port) as mover:
        q = np.zeros(14)
        q[YumiJoint.J1_L] = np.deg2rad(20)  # one command (within the step limit): 20° at 36°/s, 0.56 s
        answer: dict[str, BaseException] = {}

        def move() -> None:
            try:
                mover.move_to(q)
            except PlcError as exc:
                answer["error"] = exc

        thread = threading.Thread(target=move)
        thread.start()
        assert wait_until(lambda: sim.q_actual_rad()[0] > np.deg2rad(3), timeout_s=10.0)
        with PlcClient("127.0.0.1", sim.port) as other:
            other.stop()
        thread.join(timeout=10.0)
        assert not thread.is_alive()
        e = answer["error"]
        assert isinstance(e, PlcError) and e.kind in (PlcErrorKind.STATE_CHANGED, PlcErrorKind.FAULTED)
        held = sim.q_actual_rad()[0]
        time.sleep(0.2)
        assert sim.q_actual_rad()[0] == held < np.deg2rad(19)  # the robot holds where the stop caught it
        assert sim.logic.accepted[-1].bits == CommandBits.STOP  # no later command re-latched the target
