"""Robot choice in the service (issue 15): ``GET/PUT /api/robots``, uploads, ``/api/map`` and the
semi-automatic twin mapped onto the chosen robot, an InMoov / NAO cell driven through its robot-PC emulator
on loopback (limits, stop, watchdog fault, reset), and the mirror of a hand-set twin."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from pose2robot.robots import get_profile
from pose2robot.robots.link.emulator import RobotEmulator
from pose2robot.twins.human.manual import set_joints
from pose2robot.twins.human.model import HumanTwin, mirror_twin
from pose2robot.twins.human.skeleton import Skeleton
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES

from .helpers import AUTH, FakeEstimator, assert_error, make_client

ARM_UP = {"left_elbow": {"euler_deg": [0.0, -90.0, 0.0]}}


def _q(transfer: dict, robot: str) -> np.ndarray:
    names = get_profile(robot).joint_names
    assert transfer["robot"]["order"] == list(names)
    return np.array([transfer["robot"]["joints"][n] for n in names])


def test_the_chosen_robot_maps_uploads_skeletons_and_the_twin(client, estimator, photo_jpg):
    robots = client.get("/api/robots").json()
    assert [r["name"] for r in robots["robots"]] == ["yumi", "inmoov", "nao"]
    assert robots["selected"] == robots["cell"] == "yumi" and not any(r["connected"] for r in robots["robots"])
    assert robots["robots"][2]["joints"] == list(get_profile("nao").joint_names)
    chosen = client.put("/api/robots/selected", json={"robot": "nao"})
    assert chosen.status_code == 200 and chosen.json()["selected"] == "nao"
    assert client.get("/api/health").json()["robot"] == {"cell": "yumi", "selected": "nao"}

    nao = get_profile("nao")
    up = client.post("/api/transfers", files={"image": ("p.jpg", photo_jpg, "image/jpeg")}).json()
    assert up["robot"]["name"] == "nao"
    np.testing.assert_allclose(_q(up, "nao"), nao.map_skeleton(estimator.p_body_m).q_rad, atol=1e-12)
    assert up["view"]["robot"]["name"] == "nao" and len(up["view"]["robot"]["arms_m"]["left"]) == 3

    out = client.put("/api/twin", json={"joints": ARM_UP}).json()  # the sliders drive the chosen robot
    twin = client.app.state.service.session.twin
    np.testing.assert_allclose(_q(out["transfer"], "nao"), nao.map_twin(twin).q_rad, atol=1e-12)
    assert not nao.limit_violations(_q(out["transfer"], "nao"))
    follow = out["slider_labels"]["left_elbow"]["robot_joints"]
    assert follow and set(follow) <= {"LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"}
    assert out["slider_labels"]["head"]["robot_joints"]  # NAO's head follows (YuMi's does not)

    skeleton = Skeleton(estimator.p_body_m).to_json()
    inmoov = client.post("/api/map", json=skeleton, params={"robot": "inmoov"}).json()  # one-off, choice kept
    np.testing.assert_allclose(
        _q(inmoov, "inmoov"), get_profile("inmoov").map_skeleton(estimator.p_body_m).q_rad, atol=1e-6
    )
    assert client.get("/api/robots").json()["selected"] == "nao"
    report = client.get(inmoov["report_url"])
    assert report.status_code == 200 and "InMoov joint targets" in report.text
    scene = client.get(f"/api/transfers/{inmoov['id']}/scene").json()
    assert any(p.endswith("/robot/torso_link") for p in scene["paths"]) and scene["info"]["robot"] == "inmoov"

    assert_error(client.put("/api/robots/selected", json={"robot": "atlas"}), 422, "ValidationError", "nao")
    assert_error(client.post("/api/map", json=skeleton, params={"robot": "atlas"}), 400, "InvalidInput", "nao")
    client.put("/api/robots/selected", json={"robot": "yumi"})
    back = client.get("/api/twin").json()["transfer"]
    assert back["robot"]["order"] == list(URDF_JOINT_NAMES) and "name" not in back["robot"]  # YuMi's JSON as before


def test_with_mirror_the_hand_set_twin_is_mirrored_too(estimator, photo_jpg):
    """The hardening helper's note: with mirror on, a hand-set twin was mapped without the mirror, so a
    slider on the person's left arm moved the robot's left arm (and the slider labels said so)."""
    with make_client(estimator, mirror=True) as c:
        neutral = c.post("/api/twin/reset", json={"from": "neutral"}).json()
        moved = c.put("/api/twin", json={"joints": ARM_UP}).json()
        q0, q1 = _q(neutral["transfer"], "yumi"), _q(moved["transfer"], "yumi")
        changed = {n for n, a, b in zip(URDF_JOINT_NAMES, q0, q1, strict=True) if abs(a - b) > 1e-6}
        assert changed and all(n.endswith("_r") for n in changed)  # the person's left arm -> the robot's right
        assert all(n.endswith("_r") for n in moved["slider_labels"]["left_elbow"]["robot_joints"])
        # an uploaded photo: the sliders start from the person's pose, and it maps to the photo's targets
        up = c.post("/api/transfers", files={"image": ("p.jpg", photo_jpg, "image/jpeg")}).json()
        twin = c.get("/api/twin").json()
        np.testing.assert_array_equal(_q(twin["transfer"], "yumi"), _q(up, "yumi"))
        session_twin = c.app.state.service.session.twin
        recognised = c.app.state.service.session.get(up["id"]).mapping.twin
        np.testing.assert_array_equal(mirror_twin(session_twin).r_local, recognised.r_local)
    with make_client(estimator) as c:  # without mirror nothing is reflected
        moved = c.put("/api/twin", json={"joints": ARM_UP, "from": "neutral"}).json()
        assert all(n.endswith("_l") for n in moved["slider_labels"]["left_elbow"]["robot_joints"])
        rest = HumanTwin.default().rest_pose()
        np.testing.assert_allclose(
            _q(moved["transfer"], "yumi"), get_profile("yumi").map_twin(set_joints(rest, ARM_UP)).q_rad, atol=1e-12
        )


@pytest.fixture(params=["inmoov", "nao"])
def line_cell(request, estimator):
    profile = get_profile(request.param)
    with RobotEmulator(profile, port=0, watchdog_s=0.3) as sim:
        with make_client(estimator, plc=("127.0.0.1", sim.port), robot=profile.name) as c:
            yield profile, sim, c


def test_a_line_robot_cell_follows_the_sliders_within_its_limits(line_cell):
    profile, sim, c = line_cell
    robots = c.get("/api/robots").json()
    assert robots["selected"] == robots["cell"] == profile.name
    assert [r["name"] for r in robots["robots"] if r["connected"]] == [profile.name]
    out = c.put("/api/twin?send=true", json={"joints": ARM_UP, "from": "neutral"}, headers=AUTH)
    assert out.status_code == 200, out.text
    t = out.json()["transfer"]
    q = _q(t, profile.name)
    assert t["plc"]["state"] == "AT_TARGET" and t["plc"]["steps"] == sim.accepted_sets
    np.testing.assert_allclose(sim.q_actual, q, atol=1e-3)
    assert sim.refused_sets == 0  # no SET ever left the limits
    assert t["accuracy"]["type_ii_robot_actual"]["mean"] == pytest.approx(t["accuracy"]["type_ii"]["mean"], abs=0.5)
    state = c.get("/api/robot/state").json()
    assert (
        state["state"] == "OK" and state["robot"] == profile.name and set(state["actual"]) == set(profile.joint_names)
    )
    assert state["last_delivered"]["transfer_id"] == t["id"]
    time.sleep(0.5)  # longer than the watchdog: the connection was released (STOP), nothing latched
    assert c.get("/api/robot/state").json()["fault"] is None

    bad = dict(zip(profile.joint_names, map(float, profile.home_rad), strict=True))
    bad[profile.joint_names[0]] = float(profile.upper_rad[0]) + 0.1
    sets = sim.accepted_sets
    refused = c.post("/api/robot/send", json={"joints": bad}, headers=AUTH)
    assert_error(refused, 422, "JointLimitError", profile.joint_names[0])
    assert sim.accepted_sets == sets and sim.refused_sets == 0  # refused before anything was sent
    assert_error(c.post("/api/robot/send", json={"joints": {"x": 0.0}}, headers=AUTH), 400, "InvalidInput", "missing")

    c.put("/api/robots/selected", json={"robot": "yumi"})  # map onto another robot: shown, never sent
    other = c.put("/api/twin?send=true", json={"joints": ARM_UP}, headers=AUTH)
    assert_error(other, 409, "RobotMismatch", "cell's robot")
    assert sim.accepted_sets == sets


def test_a_line_robot_watchdog_fault_is_503_until_reset(line_cell):
    profile, sim, c = line_cell
    c.post("/api/twin/reset", json={"from": "neutral"})
    with profile.client("127.0.0.1", sim.port) as other:  # another PC sends, then goes silent
        other.send_targets(profile.home_rad)
        deadline = time.monotonic() + 3.0
        while not sim.fault and time.monotonic() < deadline:
            time.sleep(0.02)
        other.close(release=False)
    assert sim.fault == "watchdog"
    state = c.get("/api/robot/state").json()
    assert state["state"] == "FAULTED" and "watchdog" in state["fault"]["text"]
    refused = c.put("/api/twin?send=true", json={"joints": ARM_UP}, headers=AUTH)
    assert_error(refused, 503, "RobotLinkError", "watchdog", "retry")
    assert c.get("/api/health").json()["plc"]["last_error"]
    reset = c.post("/api/robot/reset", headers=AUTH)
    assert reset.status_code == 200 and reset.json()["state"] == "OK"
    assert c.put("/api/twin?send=true", json={"joints": ARM_UP}, headers=AUTH).status_code == 200


def test_a_stop_cuts_a_line_robot_move_short():
    profile = get_profile("inmoov")  # 1 rad/s shoulders: a 0.8 rad move takes ~0.8 s
    with (
        RobotEmulator(profile, port=0) as sim,
        make_client(FakeEstimator(), plc=("127.0.0.1", sim.port), robot="inmoov") as c,
    ):
        i = profile.joint_names.index("l_shoulder_lift_joint")
        q = dict(zip(profile.joint_names, map(float, profile.home_rad), strict=True))
        q["l_shoulder_lift_joint"] = float(profile.home_rad[i]) - 0.8
        answer = {}
        mover = threading.Thread(
            target=lambda: answer.update(r=c.post("/api/robot/send", json={"joints": q}, headers=AUTH))
        )
        mover.start()
        deadline = time.monotonic() + 3.0
        while profile.home_rad[i] - sim.q_actual[i] < 0.05 and time.monotonic() < deadline:
            time.sleep(0.01)
        stop = c.post("/api/robot/stop", headers=AUTH)
        mover.join(timeout=5.0)
        assert not mover.is_alive() and stop.status_code == 200, stop.text
        assert_error(answer["r"], 409, "MotionStopped", "stop")
        held = sim.q_actual[i]
        time.sleep(0.2)
        assert sim.q_actual[i] == pytest.approx(held, abs=1e-9)  # it holds
        assert 0.05 <= profile.home_rad[i] - held < 0.7  # it had moved, and was cut short
