"""A stream that drives the robot: the real app, the PLC emulator on loopback, a BVH sender on loopback.

Start with ``"robot": true``, see the emulator's read-back move, stop it (stream stop, robot stop, a send
that takes over, service shutdown): the robot holds and no further write reaches the PLC. One mover at a
time: a single move while the stream drives, and a stream while a single move runs, are 409 RobotBusy.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from pose2robot.plc.emulator import PlcEmulator
from pose2robot.plc.registers import FaultCode
from pose2robot.sequences.bvh_stream import send_bvh
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

from .helpers import AUTH, assert_error, make_client

WALK = Path(__file__).parents[1] / "data" / "bandai_style_walk.bvh"
START = {"listen_port": 0, "mapping": "euler", "robot": True}


def _poll(fn, timeout_s: float = 20.0):  # noqa: ANN001, ANN202 - a predicate's value, once truthy
    deadline = time.monotonic() + timeout_s
    while True:
        value = fn()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.05)


def _status(client: TestClient) -> dict:
    return client.get("/api/stream/status").json()


def _start_streaming(client: TestClient, sim: PlcEmulator) -> tuple[threading.Thread, np.ndarray]:
    """Start a robot stream, send the walk take to it (looped for 30 s), wait until the PLC's read-back
    has moved; returns the sender thread and the robot's pose before the stream."""
    q_before = sim.q_actual_rad().copy()
    r = client.post("/api/stream/start", json=START, headers=AUTH)
    assert r.status_code == 200, r.text
    s = r.json()
    assert s["robot"]["delivery"] and s["robot"]["drives"], s
    port = int(s["listen"].rsplit(":", 1)[1])

    def send() -> None:
        try:
            send_bvh(WALK, "127.0.0.1", port, rate_hz=60, duration_s=30.0)
        except Exception:  # noqa: BLE001 - the receiver closes when the stream stops
            pass

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    moved = _poll(lambda: np.max(np.abs(sim.q_actual_rad() - q_before)) > 0.05)
    assert moved, _status(client)
    return sender, q_before


def _assert_holds(client: TestClient, sim: PlcEmulator) -> None:
    """The stream released the robot: no further write, the read-back stays, the PLC state is IDLE."""
    s = _status(client)
    assert s["state"] == "stopped" and not s["robot"]["drives"], s
    writes, q = sim.writes, sim.q_actual_rad().copy()
    time.sleep(0.4)
    assert sim.writes == writes
    np.testing.assert_allclose(sim.q_actual_rad(), q, atol=1e-9)
    state = client.get("/api/robot/state").json()
    assert state["state"] == "IDLE", state


@pytest.fixture
def sim() -> Iterator[PlcEmulator]:
    with PlcEmulator(port=0) as emulator:
        yield emulator


@pytest.fixture
def robot_client(sim: PlcEmulator) -> Iterator[TestClient]:
    with make_client(None, plc=("127.0.0.1", sim.port)) as c:
        yield c


def test_stream_drives_the_robot_and_stop_makes_it_hold(robot_client: TestClient, sim: PlcEmulator) -> None:
    sender, _ = _start_streaming(robot_client, sim)
    s = _status(robot_client)
    assert s["state"] == "running" and s["robot"]["commands"] > 0 and s["frames"] > 0, s
    assert robot_client.get("/api/health").json()["plc"]["holder"].startswith("the live stream (listening on")
    assert s["robot"]["address"] == f"127.0.0.1:{sim.port}"
    # the robot follows the stream's commands (the newest acknowledged command vs the read-back)
    np.testing.assert_allclose(s["robot"]["q_actual_rad"], sim.q_actual_rad(), atol=0.2)
    r = robot_client.post("/api/stream/stop", headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "stopped"
    _assert_holds(robot_client, sim)
    assert robot_client.get("/api/health").json()["plc"]["holder"] is None
    sender.join(timeout=5)
    # the link is free again: a single move runs
    q = dict(zip(URDF_JOINT_NAMES, sim.q_actual_rad().tolist(), strict=True))
    assert robot_client.post("/api/robot/send", json={"joints": q}, headers=AUTH).status_code == 200


def test_one_mover_at_a_time(robot_client: TestClient, sim: PlcEmulator) -> None:
    """While a stream drives, a single move is 409 naming the stream; take_over stops the stream first."""
    sender, _ = _start_streaming(robot_client, sim)
    q = dict(zip(URDF_JOINT_NAMES, np.zeros(14).tolist(), strict=True))
    writes = sim.writes
    r = robot_client.post("/api/robot/send", json={"joints": q}, headers=AUTH)
    assert_error(r, 409, "RobotBusy", "live stream", "/api/stream/stop", "take_over")
    assert _poll(lambda: sim.writes > writes, 10.0)  # the stream kept driving
    assert_error(robot_client.post("/api/robot/reset", headers=AUTH), 409, "RobotBusy", "live stream")
    r = robot_client.post("/api/robot/send", json={"joints": q, "take_over": True}, headers=AUTH)
    assert r.status_code == 200, r.text
    np.testing.assert_allclose(sim.q_actual_rad(), np.zeros(14), atol=1.5e-3)
    s = _status(robot_client)
    assert s["state"] == "stopped" and not s["robot"]["drives"], s
    sender.join(timeout=5)


def test_stream_refused_while_a_single_move_runs(robot_client: TestClient, sim: PlcEmulator) -> None:
    sim.set_speed_scale(0.05)  # a far move then takes seconds
    q = dict(zip(URDF_JOINT_NAMES, np.zeros(14).tolist(), strict=True))
    q["yumi_joint_1_l"] = 1.0
    mover = threading.Thread(
        target=lambda: robot_client.post("/api/robot/send", json={"joints": q}, headers=AUTH), daemon=True
    )
    mover.start()
    assert _poll(lambda: sim.q_actual_rad()[0] > 0.01)
    r = robot_client.post("/api/stream/start", json=START, headers=AUTH)
    assert_error(r, 409, "RobotBusy", "single move")
    assert _status(robot_client)["state"] == "idle"
    robot_client.post("/api/robot/stop", headers=AUTH)
    mover.join(timeout=10)
    # now the stream can claim the robot
    r = robot_client.post("/api/stream/start", json=START, headers=AUTH)
    assert r.status_code == 200 and r.json()["robot"]["drives"], r.text
    assert robot_client.post("/api/stream/stop", headers=AUTH).status_code == 200


def test_robot_stop_stops_the_stream(robot_client: TestClient, sim: PlcEmulator) -> None:
    sender, _ = _start_streaming(robot_client, sim)
    r = robot_client.post("/api/robot/stop", headers=AUTH)
    assert r.status_code == 200, r.text
    assert _poll(lambda: _status(robot_client)["state"] == "stopped", 5.0)
    _assert_holds(robot_client, sim)
    sender.join(timeout=5)


def test_plc_fault_ends_the_stream_and_frees_the_link(robot_client: TestClient, sim: PlcEmulator) -> None:
    """A fault mid-stream: the stream fails naming it, releases the robot; reset clears it, a move runs."""
    sender, _ = _start_streaming(robot_client, sim)
    sim.injection.reject_code = FaultCode.ROBOT_FAULT
    s = _poll(lambda: (st := _status(robot_client))["state"] == "failed" and not st["robot"]["drives"] and st)
    assert s and "PlcError" in s["error"] and "fault" in s["error"].lower(), _status(robot_client)
    assert robot_client.get("/api/robot/state").json()["state"] == "FAULTED"
    sim.injection.reject_code = None
    assert robot_client.post("/api/robot/reset", headers=AUTH).json()["state"] == "IDLE"
    q = dict(zip(URDF_JOINT_NAMES, sim.q_actual_rad().tolist(), strict=True))
    assert robot_client.post("/api/robot/send", json={"joints": q}, headers=AUTH).status_code == 200
    sender.join(timeout=5)


def test_service_shutdown_stops_the_stream(sim: PlcEmulator) -> None:
    with make_client(None, plc=("127.0.0.1", sim.port)) as c:
        sender, _ = _start_streaming(c, sim)
        stream = c.app.state.live_stream  # type: ignore[attr-defined]
    assert not stream.thread.is_alive() and stream.hold.released.is_set()
    writes = sim.writes
    time.sleep(0.4)
    assert sim.writes == writes
    sender.join(timeout=5)


def test_robot_stream_needs_the_token_and_a_plc(sim: PlcEmulator) -> None:
    with make_client(None, plc=("127.0.0.1", sim.port)) as c:
        assert_error(c.post("/api/stream/start", json=START), 401, "Unauthorized")
        assert sim.writes == 0 and c.get("/api/stream/status").json() == {"state": "idle"}
    with make_client(None) as c:  # no PLC configured
        assert_error(c.post("/api/stream/start", json=START, headers=AUTH), 503, "ServiceUnavailable", "--plc")
        r = c.post("/api/stream/start", json={**START, "robot": False}, headers=AUTH)
        assert r.status_code == 200 and not r.json()["robot"]["drives"]
        c.post("/api/stream/stop", headers=AUTH)


def test_stream_page_offers_robot_delivery_and_shows_it(robot_client: TestClient) -> None:
    page = robot_client.get("/static/stream.html").text
    assert 'id="robot"' in page and 'id="robot-status"' in page
    script = robot_client.get("/static/stream.js").text
    assert 'robot: $("robot").checked' in script and "r.drives" in script and "missed_deadlines" in script
