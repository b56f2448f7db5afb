"""Robot endpoints against the PLC emulator (a real Modbus TCP server on loopback): auth, delivery,
read-back, stop, faults, and a PLC that is down."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from pose2robot.mapping.retarget import robot_pose_accuracy
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.plc.registers import CommandBits, FaultCode
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

from .helpers import AUTH, TOKEN, assert_error, make_client

ARM_UP = {"left_elbow": {"euler_deg": [0.0, -90.0, 0.0]}}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def joints_body(q: np.ndarray) -> dict:
    return {"joints": dict(zip(URDF_JOINT_NAMES, map(float, q), strict=True))}


WRITE_ENDPOINTS = [
    ("post", "/api/robot/stop", None),
    ("post", "/api/robot/reset", None),
    ("post", "/api/robot/send", joints_body(np.zeros(14))),
    ("put", "/api/twin?send=true", {"joints": ARM_UP}),
    ("post", "/api/twin/reset?send=true", {"from": "neutral"}),
    ("post", "/api/map?send=true", {"joints": {}}),
]


@pytest.mark.parametrize(("method", "path", "body"), WRITE_ENDPOINTS)
@pytest.mark.parametrize("header", [None, "Bearer wrong-token", f"Basic {TOKEN}", f"Bearer {TOKEN}x"])
def test_robot_moving_endpoints_need_the_token(robot_client, sim, method, path, body, header):
    headers = {} if header is None else {"Authorization": header}
    r = robot_client.request(method, path, json=body, headers=headers)
    assert_error(r, 401, "Unauthorized", "token")
    assert sim.writes == 0  # nothing reached the PLC


def test_without_a_configured_token_robot_control_is_off(estimator, sim):
    with make_client(estimator, plc=("127.0.0.1", sim.port), token=None) as c:
        r = c.post("/api/robot/stop", headers=AUTH)
        assert_error(r, 403, "RobotControlDisabled", "POSE2ROBOT_TOKEN", "--token-file")
        assert c.get("/api/health").json()["robot_control"] is False
        assert c.get("/api/robot/state").status_code == 200  # reading stays possible
    assert sim.writes == 0


def test_state_is_read_only_and_needs_no_token(robot_client, sim):
    r = robot_client.get("/api/robot/state")
    assert r.status_code == 200, r.text
    out = r.json()
    assert list(out["actual"]) == list(URDF_JOINT_NAMES) and out["state"] == "IDLE" and out["fault"] is None
    assert out["speed_override"] == 1.0
    assert sim.writes == 0


def test_twin_send_drives_the_robot_there_and_reads_back(robot_client, sim):
    r = robot_client.put("/api/twin?send=true", json={"joints": ARM_UP}, headers=AUTH)
    assert r.status_code == 200, r.text
    transfer = r.json()["transfer"]
    target = np.array(list(transfer["robot"]["joints"].values()))
    plc = transfer["plc"]
    assert plc["delivered"] and plc["state"] == "AT_TARGET"
    np.testing.assert_allclose(list(plc["actual"].values()), target, atol=1.5e-3)
    np.testing.assert_allclose(sim.q_actual_rad(), target, atol=1.5e-3)
    actual_acc = transfer["accuracy"]["type_ii_robot_actual"]
    stored = robot_client.app.state.service.session.get(transfer["id"])
    q_actual = np.array(list(plc["actual"].values()))
    assert actual_acc["mean"] == pytest.approx(robot_pose_accuracy(stored.mapping.source, q_actual).to_json()["mean"])
    # AT_TARGET allows 1e-3 rad per axis: at the corners of that box this pose's accuracy moves by up to
    # 1.03 % (300 sampled corners), so 0.5 % (the old bound) failed now and then under load (99.46 %)
    assert actual_acc["mean"] == pytest.approx(transfer["accuracy"]["type_ii"]["mean"], abs=1.5)
    assert "plc" in transfer["timings_ms"]
    state = robot_client.get("/api/robot/state").json()
    assert state["last_delivered"]["transfer_id"] == transfer["id"]
    assert robot_client.get("/api/health").json()["plc"]["last_state"] == "IDLE"  # released after the read
    assert robot_client.get(f"/api/transfers/{transfer['id']}").json()["plc"]["delivered"] is True


def test_upload_send_and_send_by_transfer_id_and_by_joints(robot_client, sim, photo_jpg):
    r = robot_client.post("/api/transfers?send=true", files={"image": ("p.jpg", photo_jpg)}, headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.json()["plc"]["state"] == "AT_TARGET"
    twin = robot_client.get("/api/twin").json()["transfer"]  # stored, not sent
    r = robot_client.post("/api/robot/send", json={"transfer_id": twin["id"]}, headers=AUTH)
    assert r.status_code == 200 and r.json()["id"] == twin["id"] and r.json()["plc"]["delivered"]
    q = np.deg2rad([20, -30, 10, -40, 5, 10, 0, -20, -30, -10, -40, -5, 10, 0])
    r = robot_client.post("/api/robot/send", json=joints_body(q), headers=AUTH)
    assert r.status_code == 200, r.text
    np.testing.assert_allclose(list(r.json()["actual"].values()), q, atol=1.5e-3)
    np.testing.assert_allclose(sim.q_actual_rad(), q, atol=1.5e-3)


def test_unsafe_or_malformed_targets_are_refused_before_writing(robot_client, sim):
    q = np.zeros(14)
    q[1] = np.deg2rad(60)  # joint 2 above +43.5°
    writes = sim.writes
    r = robot_client.post("/api/robot/send", json=joints_body(q), headers=AUTH)
    assert_error(r, 422, "JointLimitError", "yumi_joint_2_l")
    (violation,) = r.json()["error"]["details"]["violations"]  # the fields, for the page to phrase
    assert (violation["joint"], violation["quantity"], violation["unit"]) == ("yumi_joint_2_l", "angle", "rad")
    assert violation["value"] == pytest.approx(np.deg2rad(60), abs=1e-6)
    assert violation["upper"] == pytest.approx(np.deg2rad(43.5)) and violation["lower"] < 0
    partial = {"joints": {"yumi_joint_1_l": 0.0}}
    assert_error(
        robot_client.post("/api/robot/send", json=partial, headers=AUTH),
        400,
        "InvalidInput",
        "missing",
        "yumi_joint_6_r",
    )
    both = {"joints": {"yumi_joint_1_l": 0.0}, "transfer_id": "x"}
    assert_error(robot_client.post("/api/robot/send", json=both, headers=AUTH), 422, "ValidationError", "exactly one")
    assert_error(robot_client.post("/api/robot/send", json={"transfer_id": "nope"}, headers=AUTH), 404, "NotFound")
    assert sim.writes == writes


def test_stop_cuts_a_move_short_and_the_robot_holds():
    with (
        PlcEmulator(port=0, speed_scale=0.1) as slow,
        make_client(None, plc=("127.0.0.1", slow.port)) as c,
    ):  # 18°/s: 90° takes 5 s
        q = np.zeros(14)
        q[0] = np.deg2rad(90)
        answer = {}

        def move() -> None:
            answer["r"] = c.post("/api/robot/send", json=joints_body(q), headers=AUTH)

        mover = threading.Thread(target=move)
        mover.start()
        deadline = time.monotonic() + 3.0
        while slow.q_actual_rad()[0] < np.deg2rad(3) and time.monotonic() < deadline:
            time.sleep(0.02)
        stop = c.post("/api/robot/stop", headers=AUTH)
        t_stop = time.monotonic()
        mover.join(timeout=5.0)
        assert not mover.is_alive()
        assert stop.status_code == 200, stop.text
        assert time.monotonic() - t_stop < 1.0
        assert_error(answer["r"], 409, "MotionStopped", "stop")
        assert slow.logic.accepted[-1].bits == CommandBits.STOP  # a controlled stop, not just a release
        held = slow.q_actual_rad()[0]
        time.sleep(0.3)
        assert slow.q_actual_rad()[0] == pytest.approx(held, abs=1e-4)  # not moving any more
        assert np.deg2rad(3) <= held < np.deg2rad(60)  # it had moved, and was cut well short of 90°
        # a new send after the stop moves again
        q[0] = held + np.deg2rad(2)
        assert c.post("/api/robot/send", json=joints_body(q), headers=AUTH).status_code == 200


def test_fault_is_reported_and_reset_clears_it(robot_client, sim):
    sim.injection.reject_code = FaultCode.ROBOT_FAULT
    r = robot_client.put("/api/twin?send=true", json={"joints": ARM_UP}, headers=AUTH)
    message = assert_error(r, 503, "PlcError", "fault", "retry with POST /api/robot/send")
    assert "transfer_id" in message
    details = r.json()["error"]["details"]
    assert (details["kind"], details["fault_code"], details["fault_joint"]) == ("faulted", FaultCode.ROBOT_FAULT, None)
    state = robot_client.get("/api/robot/state").json()
    assert state["state"] == "FAULTED" and state["fault"]["code"] == FaultCode.ROBOT_FAULT
    assert state["fault"]["name"] == "ROBOT_FAULT"
    r = robot_client.post("/api/robot/send", json=joints_body(np.zeros(14)), headers=AUTH)
    assert_error(r, 503, "PlcError", "POST /api/robot/reset first")  # the API's own remedy
    sim.injection.reject_code = None
    reset = robot_client.post("/api/robot/reset", headers=AUTH)
    assert reset.status_code == 200 and reset.json()["state"] == "IDLE" and reset.json()["fault"] is None


def test_plc_down_is_503_with_the_reason_while_health_stays_200(estimator):
    port = free_port()  # nothing listens here
    with make_client(estimator, plc=("127.0.0.1", port), plc_connect_timeout_s=0.3) as c:
        r = c.get("/api/robot/state")
        assert_error(r, 503, "PlcError", "unreachable", f"127.0.0.1:{port}")
        assert r.json()["error"]["details"] == {"kind": "unreachable", "address": f"127.0.0.1:{port}"}
        r = c.put("/api/twin?send=true", json={"joints": ARM_UP}, headers=AUTH)
        assert_error(r, 503, "PlcError", "unreachable", "was computed and kept")
        assert_error(c.post("/api/robot/stop", headers=AUTH), 503, "PlcError", "unreachable")
        health = c.get("/api/health")
        assert health.status_code == 200
        assert health.json()["plc"]["address"] == f"127.0.0.1:{port}"
        assert "unreachable" in health.json()["plc"]["last_error"]
        assert c.get("/api/twin").status_code == 200  # the rest of the service keeps working


def test_plc_restart_mid_move_is_503_and_recorded_in_health():
    """Issue 13 item 3: was 422 JointLimitError "would move 57° in one command", health last_error empty."""
    sim = PlcEmulator(port=0, speed_scale=0.5).start()
    restarted: list[PlcEmulator] = []
    q = np.zeros(14)
    q[0] = np.deg2rad(150)  # 150° at 90°/s: 1.7 s

    def restart_once_moving() -> None:
        deadline = time.monotonic() + 10.0
        while sim.q_actual_rad()[0] < np.deg2rad(45) and time.monotonic() < deadline:
            time.sleep(0.01)
        sim.stop()
        restarted.append(PlcEmulator(port=sim.port).start())

    try:
        with make_client(None, plc=("127.0.0.1", sim.port), plc_connect_timeout_s=3.0) as c:
            threading.Thread(target=restart_once_moving).start()
            r = c.post("/api/robot/send", json=joints_body(q), headers=AUTH)
            assert_error(r, 503, "PlcError", "state changed underneath")
            assert r.json()["error"]["details"]["kind"] == "state_changed"
            health = c.get("/api/health").json()["plc"]
            assert "state changed underneath" in health["last_error"] and health["last_state"] is None
    finally:
        sim.stop()
        for s in restarted:
            s.stop()
