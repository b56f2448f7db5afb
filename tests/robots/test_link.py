"""The robot-PC line protocol on loopback: delivery, limits (client and robot side), drop, no ack, watchdog."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from pose2robot.errors import InvalidInput, JointLimitError
from pose2robot.robots import get_profile
from pose2robot.robots.link.client import RobotLinkClient, RobotLinkError
from pose2robot.robots.link.emulator import RobotEmulator
from pose2robot.robots.link.protocol import decode, encode

ROBOTS = ("inmoov", "nao")


@pytest.fixture(params=ROBOTS)
def link(request):
    profile = get_profile(request.param)
    with RobotEmulator(profile, port=0, watchdog_s=5.0) as sim:
        client = RobotLinkClient(profile, "127.0.0.1", sim.port, timeout_s=0.3)
        client.connect()
        yield profile, sim, client
        client.close()


def _target(profile) -> np.ndarray:
    return profile.home_rad + 0.05 * (profile.upper_rad - profile.home_rad)


def _wait(pred, limit_s: float = 3.0) -> bool:
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.01)
    return False


def test_delivered_and_robot_moves_within_velocity(link) -> None:
    profile, sim, client = link
    q = _target(profile)
    result = client.send_targets(q)
    assert result.reconnects == 0 and sim.accepted_sets == 1
    np.testing.assert_array_equal(sim.q_target, q)  # repr floats: exact
    assert _wait(lambda: np.allclose(client.read_joints(), q, atol=1e-9))
    assert not profile.limit_violations(client.read_joints())


def test_out_of_limit_refused_and_nothing_sent(link) -> None:
    profile, sim, client = link
    bad = np.array(profile.home_rad)
    bad[3] = profile.upper_rad[3] + 0.01
    before = client.sent_lines
    with pytest.raises(JointLimitError, match="refused before sending") as err:
        client.send_targets(bad)
    assert (err.value.joint, err.value.value) == (profile.joint_names[3], bad[3])
    assert (err.value.lower, err.value.upper) == (profile.lower_rad[3], profile.upper_rad[3])
    for q in (np.full(len(profile.joint_names), np.nan), np.zeros(3)):  # not a joint vector at all
        with pytest.raises(InvalidInput, match="refused before sending"):
            client.send_targets(q)
    assert client.sent_lines == before
    assert sim.accepted_sets == 0 and sim.refused_sets == 0  # the robot PC never saw them


def test_robot_side_refuses_out_of_limit_set(link) -> None:
    profile, sim, _ = link
    bad = np.array(profile.home_rad)
    bad[0] = profile.lower_rad[0] - 0.5
    with socket.create_connection(("127.0.0.1", sim.port), timeout=1.0) as s:
        f = s.makefile("rwb")
        f.write(encode("SET", 7, bad))
        f.flush()
        answer = decode(f.readline())
    assert answer.kind == "ERR" and answer.seq == 7 and answer.text.startswith("LIMIT")
    assert profile.joint_names[0] in answer.text
    np.testing.assert_array_equal(sim.q_target, profile.home_rad)  # nothing moved
    assert sim.refused_sets == 1


def test_dropped_connection_reconnects_and_resends(link) -> None:
    profile, sim, client = link
    sim.injection.drop_next_set = True
    result = client.send_targets(_target(profile))
    assert result.reconnects == 1 and sim.accepted_sets == 1


def test_no_ack_is_an_error(link) -> None:
    profile, sim, client = link
    sim.injection.mute = True
    with pytest.raises(RobotLinkError, match="did not answer .*no acknowledgement"):
        client.send_targets(_target(profile))


def test_watchdog_holds_until_reset() -> None:
    profile = get_profile("inmoov")
    with RobotEmulator(profile, port=0, watchdog_s=0.05) as sim:
        with RobotLinkClient(profile, "127.0.0.1", sim.port) as client:
            client.send_targets(_target(profile))
            assert _wait(lambda: sim.fault == "watchdog")
            with pytest.raises(RobotLinkError, match="holding: FAULT:watchdog"):
                client.read_joints()
            with pytest.raises(RobotLinkError, match="FAULT watchdog"):
                client.send_targets(profile.home_rad)
            client.reset()
            assert not profile.limit_violations(client.read_joints())
            client.send_targets(profile.home_rad)


def test_wrong_robot_and_unreachable() -> None:
    with RobotEmulator(get_profile("inmoov"), port=0) as sim:
        with pytest.raises(RobotLinkError, match="refused the handshake"):
            RobotLinkClient(get_profile("nao"), "127.0.0.1", sim.port).connect()
        port = sim.port
    with pytest.raises(RobotLinkError, match="cannot connect"):
        RobotLinkClient(get_profile("nao"), "127.0.0.1", port, connect_timeout_s=0.2).connect()


def test_protocol_lines() -> None:
    q = np.array([0.1, -1e-17, 3.0])
    m = decode(encode("SET", 5, q), 3)
    assert (m.kind, m.seq) == ("SET", 5) and np.array_equal(m.values, q)
    m = decode(encode("STATE", 9, q, text="FAULT:watchdog"), 3)
    assert m.text == "FAULT:watchdog" and np.array_equal(m.values, q)
    for bad, msg in [
        (b"FLY 1\n", "unknown message"),
        (b"SET x 1\n", "integer sequence"),
        (b"SET 1 a b c\n", "numbers"),
        (b"SET 1 1 2\n", "expected 3"),
        (b"PING 1 2\n", "extra"),
        (b"\xff\n", "ASCII"),
        (b"\n", "empty"),
    ]:
        with pytest.raises(InvalidInput, match=msg):
            decode(bad, 3)
