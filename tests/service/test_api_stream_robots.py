"""A stream that drives an InMoov / NAO cell: the real app, the robot-PC emulator on loopback, a BVH sender
on loopback (as ``test_api_stream_robot.py`` does for YuMi's PLC).

Start with ``"robot": true`` on a ``serve --robot inmoov|nao`` cell: the first command starts at the robot's
actual pose, the emulator's actual joints move, every SET is within the limits and acknowledged, a stalled
sender gets heartbeats instead of a watchdog fault; stop it (stream stop, robot stop, a send that takes over,
service shutdown): the robot holds and nothing more reaches the robot PC. One mover at a time; a link fault
mid-stream ends the stream and frees the link; the chosen robot must be the cell's.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from pose2robot.robots import get_profile
from pose2robot.robots.link.emulator import RobotEmulator
from pose2robot.robots.link.protocol import Message
from pose2robot.sequences.bvh import load_bvh
from pose2robot.sequences.bvh_protocol import encode_end, encode_frame, encode_header, hierarchy_text
from pose2robot.sequences.bvh_stream import send_bvh

from .helpers import AUTH, assert_error, make_client

WAVE = Path(__file__).parents[2] / "examples" / "wave.bvh"
START = {"listen_port": 0, "robot": True}
LINE_ROBOTS = ("inmoov", "nao")


class CountingEmulator(RobotEmulator):
    """The robot-PC emulator, recording every request it answers: (monotonic time, kind, values)."""

    def __init__(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003 - RobotEmulator's
        super().__init__(*args, **kwargs)
        self.requests: list[tuple[float, str, np.ndarray | None]] = []

    def _answer(self, msg: Message) -> bytes:
        self.requests.append((time.monotonic(), msg.kind, None if msg.values is None else msg.values.copy()))
        return super()._answer(msg)

    def kinds(self, since: float = 0.0) -> list[str]:
        return [kind for t, kind, _ in list(self.requests) if t >= since]

    def sets(self) -> list[np.ndarray]:
        return [v for _, kind, v in list(self.requests) if kind == "SET" and v is not None]

    def latch_fault(self, why: str) -> None:
        """The robot PC latches a fault (as its watchdog does): it holds and refuses SETs until RESET."""
        with self._lock:
            self.fault = why
            self.q_target = self.q_actual.copy()

    def actual(self) -> np.ndarray:
        with self._lock:
            return self.q_actual.copy()


def _poll(fn, timeout_s: float = 20.0):  # noqa: ANN001, ANN202 - a predicate's value, once truthy
    deadline = time.monotonic() + timeout_s
    while True:
        value = fn()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.05)


def _status(client: TestClient) -> dict:
    return client.get("/api/stream/status").json()


def _sender(port: int, seconds: float = 30.0) -> threading.Thread:
    def send() -> None:
        try:
            send_bvh(WAVE, "127.0.0.1", port, rate_hz=60, duration_s=seconds)
        except Exception:  # noqa: BLE001 - the receiver closes when the stream stops
            pass

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    return sender


def _start(client: TestClient) -> int:
    r = client.post("/api/stream/start", json=START, headers=AUTH)
    assert r.status_code == 200, r.text
    s = r.json()
    assert s["robot"]["delivery"] and s["robot"]["drives"], s
    return int(s["listen"].rsplit(":", 1)[1])


def _start_streaming(client: TestClient, sim: CountingEmulator) -> threading.Thread:
    """Start a robot stream, send the wave take to it (looped for 30 s), wait until the emulator's actual
    joints have moved; returns the sender thread."""
    q_before = sim.actual()
    sender = _sender(_start(client))
    assert _poll(lambda: np.max(np.abs(sim.actual() - q_before)) > 0.05), _status(client)
    return sender


def _assert_holds(client: TestClient, sim: CountingEmulator) -> None:
    """The stream released the robot: its last word was STOP, nothing more arrives, the robot stays."""
    s = _status(client)
    assert s["state"] == "stopped" and not s["robot"]["drives"], s
    assert client.get("/api/health").json()["plc"]["holder"] is None
    t0, q = time.monotonic(), sim.actual()
    time.sleep(0.4)  # the stream's heartbeat period is 0.1 s, its frames came at 60 Hz
    assert sim.kinds(since=t0) == [], sim.kinds(since=t0)
    np.testing.assert_allclose(sim.actual(), q, atol=1e-9)
    assert client.get("/api/robot/state").json()["state"] == "OK"


def _joints(robot: str, q: np.ndarray) -> dict[str, float]:
    return dict(zip(get_profile(robot).joint_names, q.tolist(), strict=True))


@pytest.fixture(params=LINE_ROBOTS)
def robot(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture
def sim(robot: str) -> Iterator[CountingEmulator]:
    emulator = CountingEmulator(get_profile(robot), port=0)  # watchdog 0.5 s
    with emulator:
        yield emulator


@pytest.fixture
def cell(robot: str, sim: CountingEmulator) -> Iterator[TestClient]:
    with make_client(None, plc=("127.0.0.1", sim.port), robot=robot) as c:
        yield c


def test_stream_drives_the_robot_from_its_actual_pose_and_stop_makes_it_hold(
    robot: str, cell: TestClient, sim: CountingEmulator
) -> None:
    profile = get_profile(robot)
    # put the robot somewhere else than home first: the stream must start there, not at home
    q_start = np.clip(profile.home_rad + 0.3, profile.lower_rad + 0.05, profile.upper_rad - 0.05)
    assert cell.post("/api/robot/send", json={"joints": _joints(robot, q_start)}, headers=AUTH).status_code == 200
    sets_before = len(sim.sets())
    sender = _start_streaming(cell, sim)
    s = _status(cell)
    assert s["state"] == "running" and s["robot"]["commands"] > 0 and s["frames"] > 0, s
    assert s["robot"]["name"] == robot and s["robot"]["address"] == f"127.0.0.1:{sim.port}", s
    assert s["mapping"] == "profile" and s["robot_arms_frame"] == "chest"
    assert list(s["joints_rad"]) == list(profile.joint_names) and set(s["robot_arms_m"]) == {"left", "right"}
    assert cell.get("/api/health").json()["plc"]["holder"].startswith("the live stream (listening on")
    first = sim.sets()[sets_before]
    np.testing.assert_allclose(first, q_start, atol=0.01)  # jerk-limited from the read-back, not from home
    # the status's read-back is the emulator's, at most ~0.2 s old (the read-back period): within v_max x 0.5 s
    assert _poll(lambda: _status(cell)["robot"]["q_actual_rad"] is not None, 5.0)
    read_back = np.array(_status(cell)["robot"]["q_actual_rad"])
    assert np.all(np.abs(read_back - sim.actual()) <= profile.velocity_rad_s * 0.5), (read_back, sim.actual())
    r = cell.post("/api/stream/stop", headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "stopped"
    assert sim.kinds()[-2:] == ["STOP", "GET"], sim.kinds()[-5:]  # the hold's controlled stop and its read-back
    _assert_holds(cell, sim)
    sets = np.array(sim.sets())
    assert sim.refused_sets == 0 and sim.accepted_sets == len(sets)  # every SET acknowledged
    assert not profile.limit_violations(sets.min(axis=0)) and not profile.limit_violations(sets.max(axis=0))
    assert _status(cell)["robot"]["commands"] == len(sets) - sets_before  # the stream's SETs, all acknowledged
    sender.join(timeout=5)
    # the link is free again: a single move runs
    q = _joints(robot, sim.actual())
    assert cell.post("/api/robot/send", json={"joints": q}, headers=AUTH).status_code == 200


def test_one_mover_at_a_time_and_take_over(robot: str, cell: TestClient, sim: CountingEmulator) -> None:
    sender = _start_streaming(cell, sim)
    home = _joints(robot, np.asarray(get_profile(robot).home_rad, dtype=float))
    n = sim.accepted_sets
    r = cell.post("/api/robot/send", json={"joints": home}, headers=AUTH)
    assert_error(r, 409, "RobotBusy", "live stream", "/api/stream/stop", "take_over")
    assert _poll(lambda: sim.accepted_sets > n, 10.0)  # the stream kept driving
    assert_error(cell.post("/api/robot/reset", headers=AUTH), 409, "RobotBusy", "live stream")
    r = cell.post("/api/robot/send", json={"joints": home, "take_over": True}, headers=AUTH)
    assert r.status_code == 200, r.text
    np.testing.assert_allclose(sim.actual(), get_profile(robot).home_rad, atol=1.5e-3)
    s = _status(cell)
    assert s["state"] == "stopped" and not s["robot"]["drives"], s
    sender.join(timeout=5)


def test_robot_stop_and_shutdown_stop_the_stream(robot: str, cell: TestClient, sim: CountingEmulator) -> None:
    sender = _start_streaming(cell, sim)
    assert cell.post("/api/robot/stop", headers=AUTH).status_code == 200
    assert _poll(lambda: _status(cell)["state"] == "stopped", 5.0)
    _assert_holds(cell, sim)
    sender.join(timeout=5)
    with make_client(None, plc=("127.0.0.1", sim.port), robot=robot) as c:
        sender = _start_streaming(c, sim)
        stream = c.app.state.live_stream  # type: ignore[attr-defined]
    assert not stream.thread.is_alive() and stream.hold.released.is_set()
    assert sim.kinds()[-2:] == ["STOP", "GET"], sim.kinds()[-5:]
    t0 = time.monotonic()
    time.sleep(0.4)
    assert sim.kinds(since=t0) == []
    sender.join(timeout=5)


@pytest.mark.parametrize("fault", ["latched", "mute"])
def test_a_link_fault_ends_the_stream_and_frees_the_link(
    robot: str, cell: TestClient, sim: CountingEmulator, fault: str
) -> None:
    """A robot PC that latches a fault (refuses SETs) or stops answering mid-stream: the stream fails naming
    it and releases the robot; once the robot PC is back (RESET), a single move runs."""
    sender = _start_streaming(cell, sim)
    if fault == "latched":
        sim.latch_fault("injected")  # one word: the STATE line carries it unquoted
    else:
        sim.injection.mute = True
    s = _poll(lambda: (st := _status(cell))["state"] == "failed" and not st["robot"]["drives"] and st, 10.0)
    assert s and "RobotLinkError" in s["error"], _status(cell)
    words = ("FAULT", "injected") if fault == "latched" else ("did not answer",)
    assert all(w in s["error"] for w in words), s["error"]
    assert cell.get("/api/health").json()["plc"]["holder"] is None
    sim.injection.mute = False
    # latched: the fault stays; mute: the STOP went unanswered (still armed), so the watchdog holds the robot
    state = _poll(lambda: (st := cell.get("/api/robot/state").json())["state"] == "FAULTED" and st, 3.0)
    assert state and ("injected" if fault == "latched" else "watchdog") in state["fault"]["text"], state
    assert cell.post("/api/robot/reset", headers=AUTH).json()["state"] == "OK"
    q = _joints(robot, sim.actual())
    assert cell.post("/api/robot/send", json={"joints": q}, headers=AUTH).status_code == 200
    sender.join(timeout=5)


def test_a_stalled_sender_gets_heartbeats_not_a_watchdog_fault(
    robot: str, cell: TestClient, sim: CountingEmulator
) -> None:
    """The BVH sender pauses 1 s (the emulator's watchdog: 0.5 s) mid-stream: the stream sends PINGs, the
    robot PC does not fault, the stream goes on when frames come again."""
    port = _start(cell)
    skeleton_text = hierarchy_text(WAVE.read_text(encoding="utf-8").splitlines(keepends=True))
    _, motion, _ = load_bvh(WAVE)
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(encode_header(skeleton_text, 60, 1 / 60).encode())
        for k in range(30):
            sock.sendall(encode_frame(k, motion[k]).encode())
            time.sleep(1 / 60)
        assert _poll(lambda: _status(cell)["frames"] == 30, 10.0), _status(cell)  # all 30 acknowledged
        t_stall = time.monotonic()
        time.sleep(1.0)
        during = sim.kinds(since=t_stall)
        assert "PING" in during and "SET" not in during, during
        assert sim.fault == "", sim.fault
        for k in range(30, 60):
            sock.sendall(encode_frame(k, motion[k]).encode())
            time.sleep(1 / 60)
        sock.sendall(encode_end(60).encode())
    s = _poll(lambda: (st := _status(cell))["state"] == "ended" and st)
    assert s and s["frames"] == 60 and s["robot"]["heartbeats"] >= 5, _status(cell)
    assert sim.fault == "" and sim.kinds()[-2:] == ["STOP", "GET"], sim.kinds()[-5:]


def test_the_chosen_robot_must_be_the_cells(sim: CountingEmulator) -> None:
    """An InMoov or NAO cell with the other robot chosen on the page: 409 naming both; without delivery the
    stream maps onto the chosen robot. A YuMi mapping name is refused for a humanoid."""
    cell_robot = sim.profile.name
    other = "inmoov" if cell_robot == "nao" else "nao"
    with make_client(None, plc=("127.0.0.1", sim.port), robot=cell_robot) as c:
        r = c.post("/api/stream/start", json={**START, "mapping": "euler"}, headers=AUTH)
        assert_error(r, 400, "InvalidInput", "mapping", "leave mapping out")
        assert c.put("/api/robots/selected", json={"robot": other}).status_code == 200
        r = c.post("/api/stream/start", json=START, headers=AUTH)
        labels = {"inmoov": "InMoov", "nao": "NAO"}
        assert_error(r, 409, "RobotMismatch", labels[other], labels[cell_robot], "without robot delivery")
        assert _status(c) == {"state": "idle"} and sim.requests == []
        r = c.post("/api/stream/start", json={**START, "robot": False}, headers=AUTH)
        assert r.status_code == 200, r.text
        assert r.json()["robot"]["name"] == other and not r.json()["robot"]["drives"]
        c.post("/api/stream/stop", headers=AUTH)
    with make_client(None, plc=("127.0.0.1", 5020), robot="yumi") as c:  # a YuMi cell, NAO chosen
        assert c.put("/api/robots/selected", json={"robot": "nao"}).status_code == 200
        assert_error(c.post("/api/stream/start", json=START, headers=AUTH), 409, "RobotMismatch", "NAO", "YuMi")


def test_stream_page_names_the_robot(cell: TestClient) -> None:
    script = cell.get("/static/stream.js").text
    assert "r.label" in script and "robot_arms_frame" in script and "/api/robots" in script


def test_a_faulted_robot_pc_fails_the_stream_before_any_command(
    robot: str, cell: TestClient, sim: CountingEmulator
) -> None:
    """The start pose cannot be read from a robot PC holding a fault: the stream fails naming it (reset
    first), nothing is sent, the link is free."""
    sim.latch_fault("watchdog")
    _start(cell)
    s = _poll(lambda: (st := _status(cell))["state"] == "failed" and not st["robot"]["drives"] and st, 10.0)
    assert s and "FAULT:watchdog" in s["error"] and "/api/robot/reset" in s["error"], _status(cell)
    assert "SET" not in sim.kinds() and cell.get("/api/health").json()["plc"]["holder"] is None
    assert cell.post("/api/robot/reset", headers=AUTH).json()["state"] == "OK"


def test_a_dropped_connection_is_reopened_and_the_stream_goes_on(cell: TestClient, sim: CountingEmulator) -> None:
    """The robot PC drops the stream's connection on a SET: the client reconnects once (HELLO) and re-sends
    the newest target; the stream keeps driving."""
    sender = _start_streaming(cell, sim)
    hellos = sim.kinds().count("HELLO")
    sim.injection.drop_next_set = True
    assert _poll(lambda: sim.kinds().count("HELLO") > hellos, 5.0)
    n = sim.accepted_sets
    assert _poll(lambda: sim.accepted_sets > n + 10, 10.0), _status(cell)
    s = _status(cell)
    assert s["state"] == "running" and s["robot"]["drives"] and s["error"] is None, s
    assert cell.post("/api/stream/stop", headers=AUTH).status_code == 200
    _assert_holds(cell, sim)
    sender.join(timeout=5)
