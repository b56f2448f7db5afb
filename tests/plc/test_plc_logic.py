"""PLC scan logic with a fake clock: handshake, rejections, watchdog state machine, reset, robot speeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pose2robot.plc.codec import decode_feedback
from pose2robot.plc.plc_logic import PlcLogic
from pose2robot.plc.registers import SEQ_WINDOW, CommandBits, FaultCode, PlcState
from pose2robot.plc.robot_sim import SimulatedYumi
from pose2robot.plc.safety import SafetyConfig
from pose2robot.twins.yumi.joints import MAX_SPEED_RAD_S, UPPER_RAD, YumiJoint

from .helpers import frame

DT = 0.004  # scan period, s


class Rig:
    """A PlcLogic plus a fake clock; ``run(words, seconds)`` scans every DT with those holding words."""

    def __init__(self, safety: SafetyConfig | None = None, speed_scale: float = 1.0) -> None:
        self.logic = PlcLogic(SimulatedYumi(speed_scale=speed_scale), safety or SafetyConfig())
        self.t = 0.0
        self.fb = None

    def run(self, words, seconds: float = DT, heartbeat_from: int | None = None):
        """Scan for ``seconds``; with ``heartbeat_from`` the PC heartbeat is bumped every scan."""
        n = max(1, round(seconds / DT))
        for k in range(n):
            w = words
            if heartbeat_from is not None:
                rx_q = np.asarray(words[:28], dtype=">u2").view(">f4").astype(float)
                w = frame(rx_q, words[28], CommandBits(words[29]), (heartbeat_from + k) & 0xFFFF)
            self.t += DT
            self.fb = decode_feedback(self.logic.scan(w, self.t))
        return self.fb


def q_with(**deg) -> np.ndarray:
    q = np.zeros(14)
    for name, value in deg.items():
        q[YumiJoint[name]] = np.deg2rad(value)
    return q


def test_never_written_block_is_ignored():
    fb = Rig().run([0] * 32, 0.1)
    assert fb.ack_seq == 0 and fb.state == PlcState.IDLE and fb.fault_code == 0


def test_accepted_command_is_acked_and_reached():
    rig = Rig()
    q = q_with(J1_L=10, J4_R=-20)
    fb = rig.run(frame(q, 7), 2 * DT)
    assert fb.ack_seq == 7 and fb.state == PlcState.IN_MOTION and fb.fault_code == 0
    fb = rig.run(frame(q, 7), 0.2, heartbeat_from=100)
    assert fb.state == PlcState.AT_TARGET
    np.testing.assert_allclose(fb.q_actual_rad, q, atol=1e-6)


@pytest.mark.parametrize("joint", [YumiJoint.J1_L, YumiJoint.J2_R, YumiJoint.J4_L, YumiJoint.J6_R])
def test_robot_moves_at_abb_max_speed(joint):
    rig = Rig()
    q = q_with(**{joint.name: 25})
    rig.run(frame(q, 1), DT)  # latch; the first scan has no elapsed time to move in
    fb = rig.run(frame(q, 1), 10 * DT, heartbeat_from=2)
    moved = fb.q_actual_rad[joint]
    assert moved == pytest.approx(MAX_SPEED_RAD_S[joint] * 10 * DT, rel=1e-6)


def test_a_command_moves_the_robot_only_from_the_scan_that_reads_it():
    """A late scan (0.1 s after the last) that reads a new target must not move the robot for the time
    before the target arrived: the robot starts from that scan (it used to gain up to a whole late scan)."""
    rig = Rig()
    rig.run([0] * 32, DT)  # a first scan: the clock is running, no command yet
    rig.t += 0.1  # the PLC was late: 0.1 s pass before the next scan, which reads the command
    fb = rig.run(frame(q_with(J1_L=25), 1), DT)
    assert fb.ack_seq == 1 and fb.q_actual_rad[YumiJoint.J1_L] == 0.0
    fb = rig.run(frame(q_with(J1_L=25), 1), DT)  # one scan period later it has moved one period's worth
    assert fb.q_actual_rad[YumiJoint.J1_L] == pytest.approx(MAX_SPEED_RAD_S[YumiJoint.J1_L] * DT, rel=1e-6)


def test_synchronised_motion_all_axes_arrive_together():
    rig = Rig()
    q = q_with(J1_L=20, J4_L=20)  # axis 4 is faster, so it is slowed to axis 1's duration
    rig.run(frame(q, 1), DT)
    fb = rig.run(frame(q, 1), 10 * DT, heartbeat_from=2)
    assert fb.q_actual_rad[YumiJoint.J1_L] == pytest.approx(fb.q_actual_rad[YumiJoint.J4_L])


@pytest.mark.parametrize(
    "q, code, joint",
    [
        (q_with(J3_L=math.nan), FaultCode.NON_FINITE_TARGET, YumiJoint.J3_L),
        (np.where(np.arange(14) == YumiJoint.J5_R, UPPER_RAD + 0.01, 0.0), FaultCode.TARGET_OUT_OF_LIMITS,
         YumiJoint.J5_R),
        (q_with(J7_L=31), FaultCode.STEP_TOO_LARGE, YumiJoint.J7_L),
    ],
)  # fmt: skip
def test_bad_targets_fault_without_ack_or_motion(q, code, joint):
    rig = Rig()
    fb = rig.run(frame(q, 3), 0.1, heartbeat_from=3)
    assert fb.ack_seq == 0 and fb.state == PlcState.FAULTED
    assert (fb.fault_code, fb.fault_joint) == (code, joint)
    np.testing.assert_array_equal(fb.q_actual_rad, np.zeros(14))


def test_step_limit_is_against_the_actual_position():
    rig = Rig()
    rig.run(frame(q_with(J1_L=29), 1), 0.3, heartbeat_from=1)  # reach 29°
    fb = rig.run(frame(q_with(J1_L=58), 2), 0.3, heartbeat_from=500)  # 29° further: allowed
    assert fb.ack_seq == 2 and fb.fault_code == 0


def test_bad_crc_faults_and_only_reset_with_fresh_seq_recovers():
    rig = Rig()
    words = frame(q_with(J1_L=5), 1)
    words[31] ^= 0x0001
    fb = rig.run(words, 0.05)
    assert fb.fault_code == FaultCode.BAD_CRC and fb.ack_seq == 0
    fb = rig.run(frame(q_with(J1_L=5), 2), 0.05, heartbeat_from=10)  # valid but not a reset: ignored
    assert fb.ack_seq == 0 and fb.state == PlcState.FAULTED
    fb = rig.run(frame(q_with(J1_L=5), 3, CommandBits.RESET | CommandBits.ENABLE), 0.05, heartbeat_from=30)
    assert fb.ack_seq == 3 and fb.fault_code == 0 and fb.state == PlcState.IDLE
    np.testing.assert_array_equal(fb.q_actual_rad, np.zeros(14))  # the reset frame's targets are not latched
    fb = rig.run(frame(q_with(J1_L=5), 4), 0.1, heartbeat_from=60)
    assert fb.ack_seq == 4 and fb.state == PlcState.AT_TARGET


def test_unknown_command_bits_fault():
    fb = Rig().run(frame(np.zeros(14), 1, CommandBits(0x80 | 1)), DT)
    assert fb.fault_code == FaultCode.BAD_COMMAND_BITS


def test_watchdog_holds_then_faults_and_needs_reset():
    safety = SafetyConfig(watchdog_hold_s=0.2, watchdog_fault_s=1.0)
    rig = Rig(safety, speed_scale=0.5)
    q = q_with(J2_L=-28)  # 28° at 90°/s: 0.31 s of motion
    rig.run(frame(q, 1), 0.1)  # heartbeat frozen from here on
    fb = rig.run(frame(q, 1), 0.08)  # 0.18 s: still fine
    assert fb.state == PlcState.IN_MOTION
    fb = rig.run(frame(q, 1), 0.04)  # 0.22 s: hold
    held = fb.q_actual_rad.copy()
    assert fb.state == PlcState.HOLDING
    assert not np.allclose(held, q)  # stopped short of the target
    fb = rig.run(frame(q, 1), 0.5)
    np.testing.assert_array_equal(fb.q_actual_rad, held)  # holding
    fb = rig.run(frame(q, 1), 0.4)  # > 1 s: fault
    assert fb.state == PlcState.FAULTED and fb.fault_code == FaultCode.WATCHDOG_TIMEOUT
    fb = rig.run(frame(q, 1), 0.1, heartbeat_from=1000)  # heartbeat back, same seq: still faulted
    assert fb.fault_code == FaultCode.WATCHDOG_TIMEOUT
    fb = rig.run(frame(held, 2, CommandBits.RESET | CommandBits.ENABLE), 0.1, heartbeat_from=2000)
    assert fb.fault_code == 0 and fb.state == PlcState.IDLE
    np.testing.assert_array_equal(fb.q_actual_rad, held)  # never resumes the stale target
    fb = rig.run(frame(q, 3), 0.3, heartbeat_from=3000)
    assert fb.ack_seq == 3 and fb.state == PlcState.AT_TARGET


def test_watchdog_hold_resumes_only_with_a_fresh_seq():
    rig = Rig(SafetyConfig(watchdog_hold_s=0.2, watchdog_fault_s=1.0))
    q = q_with(J2_L=-28)
    rig.run(frame(q, 1), 0.3)  # hold after 0.2 s
    held = rig.fb.q_actual_rad.copy()
    fb = rig.run(frame(q, 1), 0.2, heartbeat_from=10)  # heartbeat resumes: ready again, but no motion
    assert fb.state == PlcState.IDLE  # not holding any more, and no target: it waits for a fresh cmd_seq
    np.testing.assert_array_equal(fb.q_actual_rad, held)
    fb = rig.run(frame(q, 2), 0.2, heartbeat_from=100)
    assert fb.ack_seq == 2 and fb.state == PlcState.AT_TARGET


def test_enable_off_disarms_the_watchdog():
    rig = Rig()
    rig.run(frame(q_with(J1_L=5), 1), 0.1, heartbeat_from=1)
    fb = rig.run(frame(q_with(J1_L=5), 2, CommandBits(0)), 3.0)  # released, then silence
    assert fb.ack_seq == 2 and fb.state == PlcState.IDLE and fb.fault_code == 0


def test_stop_discards_the_target():
    rig = Rig()
    rig.run(frame(q_with(J1_L=25), 1), 0.05, heartbeat_from=1)
    fb = rig.run(frame(q_with(J1_L=25), 2, CommandBits.STOP | CommandBits.ENABLE), DT, heartbeat_from=100)
    stopped = fb.q_actual_rad.copy()
    fb = rig.run(frame(q_with(J1_L=25), 2, CommandBits.STOP | CommandBits.ENABLE), 0.2, heartbeat_from=200)
    assert fb.ack_seq == 2 and fb.state == PlcState.IDLE
    np.testing.assert_array_equal(fb.q_actual_rad, stopped)


@pytest.mark.parametrize("bits", [CommandBits.STOP, CommandBits.STOP | CommandBits.ENABLE], ids=["stop", "stop+enable"])
def test_stop_disarms_the_watchdog(bits):
    rig = Rig()
    rig.run(frame(q_with(J1_L=5), 1), 0.1, heartbeat_from=1)
    fb = rig.run(frame(q_with(J1_L=5), 2, bits), 3.0)  # stopped, then silence for 3 x the fault time
    assert fb.ack_seq == 2 and fb.state == PlcState.IDLE and fb.fault_code == 0


def test_ack_delay_injection():
    rig = Rig()
    rig.logic.injection.ack_delay_s = 0.05
    fb = rig.run(frame(q_with(J1_L=1), 1), 0.04, heartbeat_from=1)
    assert fb.ack_seq == 0
    fb = rig.run(frame(q_with(J1_L=1), 1), 0.02, heartbeat_from=100)
    assert fb.ack_seq == 1


def test_plc_heartbeat_counts_scans_unless_stalled():
    rig = Rig()
    a = rig.run([0] * 32, DT).plc_heartbeat
    b = rig.run([0] * 32, 5 * DT).plc_heartbeat
    assert b - a == 5
    rig.logic.injection.stall_heartbeat = True
    assert rig.run([0] * 32, 5 * DT).plc_heartbeat == b


def test_state_is_one_value_from_motion_to_arrival():
    """Issue 13 item 8: the arrival scan used to read READY|IN_MOTION|AT_TARGET at once."""
    rig = Rig()
    q = q_with(J1_L=10)
    states, at = [], []
    for k in range(40):  # 10° at 180°/s: 56 ms, 14 scans; then at rest
        fb = rig.run(frame(q, 1, hb=k + 1))
        states.append(fb.state)
        at.append(bool(np.all(np.abs(fb.q_actual_rad - q) <= rig.logic.safety.at_target_tol_rad)))
    assert all(isinstance(s, PlcState) for s in states)
    assert [s == PlcState.AT_TARGET for s in states] == at  # AT_TARGET exactly when within tolerance
    first = states.index(PlcState.AT_TARGET)
    assert set(states[:first]) == {PlcState.IN_MOTION} and set(states[first:]) == {PlcState.AT_TARGET}


def test_replayed_frame_is_refused_and_the_robot_does_not_move_back():
    """Issue 13 item 1: an old frame written again byte for byte used to be accepted (ack 2 -> 1)."""
    rig = Rig()
    old = frame(q_with(J1_L=5), 1)
    rig.run(old, 0.1, heartbeat_from=1)
    fb = rig.run(frame(q_with(J1_L=10), 2), 0.1, heartbeat_from=100)
    assert fb.ack_seq == 2 and fb.state == PlcState.AT_TARGET
    fb = rig.run(old, 0.1)  # the replay
    assert fb.ack_seq == 2 and (fb.state, fb.fault_code) == (PlcState.FAULTED, FaultCode.STALE_SEQ)
    assert fb.q_actual_rad[YumiJoint.J1_L] == pytest.approx(np.deg2rad(10), abs=1e-6)  # not moved back
    fb = rig.run(frame(fb.q_actual_rad, 3, CommandBits.RESET | CommandBits.ENABLE), 0.05, heartbeat_from=200)
    assert fb.ack_seq == 3 and fb.state == PlcState.IDLE  # a RESET ahead of the last seq recovers


@pytest.mark.parametrize(
    "last, seq, accepted",
    [(65535, 1, True), (65534, 2, True), (10, 10 + SEQ_WINDOW, True), (10, 11 + SEQ_WINDOW, False), (10, 9, False)],
)
def test_seq_window_wraps_mod_2_16(last, seq, accepted):
    rig = Rig()
    rig.logic._last_seq = last  # as if `last` was the last command processed
    fb = rig.run(frame(q_with(J1_L=1), seq), 0.05, heartbeat_from=1)
    assert (fb.ack_seq == seq) == accepted
    assert fb.fault_code == (FaultCode.NONE if accepted else FaultCode.STALE_SEQ)


@pytest.mark.parametrize("scale, word", [(1.0, 1000), (0.25, 250), (0.001, 1)])
def test_speed_override_is_published(scale, word):
    assert Rig(speed_scale=scale).run([0] * 32).speed_override == word


def test_an_older_frame_re_written_after_another_pcs_stop_does_not_resume():
    """The mover's heartbeat re-write (its cmd_seq, a new heartbeat) after another PC's STOP used to be
    handled as a new command: the target was latched again and the robot moved on."""
    rig = Rig()
    target = q_with(J1_L=25)
    rig.run(frame(target, 1), 0.02, heartbeat_from=1)
    fb = rig.run(frame(target, 2, CommandBits.STOP), DT, heartbeat_from=50)  # another PC: STOP, seq 2
    stopped = fb.q_actual_rad.copy()
    fb = rig.run(frame(target, 1, hb=99), 0.2)  # the mover re-writes its frame (seq 1) with a new heartbeat
    assert fb.ack_seq == 2 and (fb.state, fb.fault_code) == (PlcState.FAULTED, FaultCode.STALE_SEQ)
    np.testing.assert_array_equal(fb.q_actual_rad, stopped)
