"""The verdict on the API: every transfer carries it; an uncertain transfer reaches the robot (the PLC emulator
on loopback) only with ``confirm_uncertain``, else 409 with the reasons and nothing written.

Genuinely uncertain inputs: the operator page's demo photo cut to its top half, through the shipped estimator
(low joint confidences), and a skeleton whose forearm is four times too long (implausible proportions)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pose2robot.errors import Pose2RobotError
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.service.app import STATIC_DIR
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.vision.image_io import decode_image

from .helpers import AUTH, assert_error, encode, fake_skeleton_m, make_client

DEMO = Path(STATIC_DIR) / "demo.jpg"


@pytest.fixture(scope="module")
def real_estimator():
    from pose2robot.vision.estimator import PoseEstimator

    try:
        est = PoseEstimator()
    except Pose2RobotError as exc:
        pytest.skip(f"shipped estimator not available: {exc}")
    yield est
    est.close()


@pytest.fixture
def real_client(real_estimator):
    with PlcEmulator(port=0) as sim, make_client(real_estimator, plc=("127.0.0.1", sim.port)) as c:
        yield c, sim


def top_half_jpg() -> bytes:
    rgb = decode_image(DEMO.read_bytes())
    return encode(rgb[: rgb.shape[0] // 2])


def long_forearm_skeleton() -> dict:
    p = fake_skeleton_m()
    p[J.LEFT_WRIST] = p[J.LEFT_ELBOW] + 4.0 * (p[J.LEFT_WRIST] - p[J.LEFT_ELBOW])
    return {"joints": {n: [float(v) for v in p[i]] for i, n in enumerate(JOINT_NAMES)}, "units": "m"}


def test_the_demo_photo_is_ok_and_is_sent_without_confirmation(real_client):
    c, sim = real_client
    r = c.post("/api/transfers?send=true", files={"image": ("demo.jpg", DEMO.read_bytes())}, headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.json()["verdict"] == {"status": "ok", "basis": "estimate", "reasons": []}
    assert r.json()["plc"]["delivered"] and sim.writes >= 1


def test_an_uncertain_photo_needs_confirm_uncertain(real_client):
    c, sim = real_client
    r = c.post("/api/transfers", files={"image": ("top.jpg", top_half_jpg())})
    assert r.status_code == 200, r.text
    verdict = r.json()["verdict"]
    assert verdict["status"] == "uncertain" and verdict["basis"] == "estimate"
    reason = next(x for x in verdict["reasons"] if x["cause"] == "low_confidence_joints")
    assert reason["measured"] < reason["threshold"] and set(reason["joints"]) <= set(JOINT_NAMES)
    tid = r.json()["id"]

    r = c.post("/api/robot/send", json={"transfer_id": tid}, headers=AUTH)
    message = assert_error(r, 409, "UncertainPose", "uncertain", "mean confidence", "confirm_uncertain")
    assert reason["joints"][0] in message
    details = r.json()["error"]["details"]
    assert details["transfer_id"] == tid and details["verdict"]["reasons"] == verdict["reasons"]
    assert sim.writes == 0 and np.allclose(sim.q_actual_rad(), 0.0)  # nothing reached the PLC

    r = c.post("/api/robot/send", json={"transfer_id": tid, "confirm_uncertain": "yes"}, headers=AUTH)
    assert r.status_code == 422 and sim.writes == 0  # strict: only a JSON true confirms

    r = c.post("/api/robot/send", json={"transfer_id": tid, "confirm_uncertain": True}, headers=AUTH)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["plc"]["delivered"] and out["verdict"]["status"] == "uncertain" and sim.writes >= 1
    q = np.array(list(out["robot"]["joints"].values()))
    np.testing.assert_allclose(sim.q_actual_rad(), q, atol=1.5e-3)


def test_upload_with_send_keeps_an_uncertain_transfer_and_sends_it_only_confirmed(real_client):
    c, sim = real_client
    r = c.post("/api/transfers?send=true", files={"image": ("top.jpg", top_half_jpg())}, headers=AUTH)
    assert_error(r, 409, "UncertainPose", "not sent", "confirm_uncertain")
    tid = r.json()["error"]["details"]["transfer_id"]
    kept = c.get(f"/api/transfers/{tid}")
    assert kept.status_code == 200 and kept.json()["verdict"]["status"] == "uncertain" and kept.json()["plc"] is None
    assert sim.writes == 0
    r = c.post(
        "/api/transfers?send=true&confirm_uncertain=true", files={"image": ("top.jpg", top_half_jpg())}, headers=AUTH
    )
    assert r.status_code == 200, r.text
    assert r.json()["plc"]["delivered"] and sim.writes >= 1


def test_an_implausible_skeleton_is_uncertain_on_api_map(robot_client, sim):
    r = robot_client.post("/api/map", json=long_forearm_skeleton())
    assert r.status_code == 200, r.text
    verdict = r.json()["verdict"]
    assert verdict["status"] == "uncertain" and verdict["basis"] == "skeleton"
    (reason,) = verdict["reasons"]
    assert reason["cause"] == "implausible_skeleton" and reason["joints"] == ["left_forearm"]
    assert reason["measured"] > reason["threshold"] == 2.0
    r = robot_client.post("/api/map?send=true", json=long_forearm_skeleton(), headers=AUTH)
    assert_error(r, 409, "UncertainPose", "left_forearm", "implausible")
    assert sim.writes == 0
    r = robot_client.post("/api/map?send=true&confirm_uncertain=true", json=long_forearm_skeleton(), headers=AUTH)
    assert r.status_code == 200 and r.json()["plc"]["delivered"] and sim.writes >= 1


def test_a_plausible_skeleton_and_a_hand_set_twin_are_ok(robot_client, sim):
    p = fake_skeleton_m()
    body = {"joints": {n: [float(v) for v in p[i]] for i, n in enumerate(JOINT_NAMES)}, "units": "m"}
    r = robot_client.post("/api/map", json=body)
    assert r.status_code == 200 and r.json()["verdict"] == {"status": "ok", "basis": "skeleton", "reasons": []}
    r = robot_client.put(
        "/api/twin?send=true", json={"joints": {"left_elbow": {"euler_deg": [0, -90, 0]}}}, headers=AUTH
    )
    assert r.status_code == 200, r.text
    assert r.json()["transfer"]["verdict"] == {"status": "ok", "basis": "hand-set twin", "reasons": []}
    assert r.json()["transfer"]["plc"]["delivered"]
