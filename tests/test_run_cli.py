"""`pose2robot run IMAGE`: image -> skeleton -> twin -> YuMi -> PLC, against the real emulator on loopback.

Exit codes: 0 delivered, 2 bad input, 3 no person, 4 PLC unreachable / not acknowledged / fault, 5 uncertain
pose not sent. Uses the shipped weights and the committed synthetic test images (tests/data/vision); the
uncertain inputs are genuinely uncertain: a committed image cut to its top half, a box beside the person.
The wiring runs on PoseNet (``--backend posenet``: these images and boxes are chosen with it); one test checks
that the default backend is BlazePose.
"""

from __future__ import annotations

import json
import math
import socket
from pathlib import Path

import numpy as np
import pytest

from pose2robot.cli.main import main
from pose2robot.mapping.retarget import map_skeleton
from pose2robot.plc.emulator import PlcEmulator
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES, limit_violations
from pose2robot.vision.estimator import PoseEstimator

DATA = Path(__file__).resolve().parents[0] / "data" / "vision"


@pytest.fixture(scope="module")
def person_image() -> Path:
    """A committed image in which the shipped estimator finds a person."""
    with PoseEstimator() as est:
        for path in sorted(DATA.glob("person_*.png")):
            try:
                est.estimate_file(path)
            except Exception:  # noqa: BLE001 - NoPersonDetected: try the next image
                continue
            return path
    pytest.fail("the shipped weights find no person in any committed test image")


@pytest.fixture
def sim():
    with PlcEmulator(port=0) as emulator:
        yield emulator


def _run(capsys, *argv: str, backend: str = "posenet") -> tuple[int, str, str]:
    """``pose2robot run`` on PoseNet (the images and boxes here are chosen with it), or ``backend``."""
    rc = main(["run", *argv, "--backend", backend])
    out, err = capsys.readouterr()
    return rc, out, err


def _settles_at(sim: PlcEmulator, q_target: np.ndarray, timeout_s: float = 2.0) -> bool:
    """The emulated robot comes to rest on the target (float32 on the wire): AT_TARGET is said within the
    at-target tolerance, and a late scan on a loaded machine may finish the last fraction after the CLI ends."""
    import time

    deadline = time.monotonic() + timeout_s
    while not np.allclose(sim.q_actual_rad(), q_target, atol=1e-5):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_delivers_and_reports_read_back(sim, person_image, capsys) -> None:
    rc, out, err = _run(capsys, str(person_image), "--plc", f"127.0.0.1:{sim.port}", "--wait", "--json")
    assert rc == 0, err
    result = json.loads(out)
    q_target = np.array([result["robot"]["joints"][n] for n in URDF_JOINT_NAMES])
    assert not limit_violations(q_target)
    plc = result["plc"]
    assert plc["delivered"] and plc["ack_seq"] == plc["cmd_seq"] > 0
    assert plc["state"] == "AT_TARGET"
    q_actual = np.array([plc["actual"][n] for n in URDF_JOINT_NAMES])
    # what the emulator's robot holds is what we asked for (float32 on the wire); the read-back that said
    # AT_TARGET is within the PLC's at-target tolerance (a late scan on a loaded machine reads it on the way)
    assert _settles_at(sim, q_target)
    assert np.allclose(q_actual, q_target, atol=sim.logic.safety.at_target_tol_rad)
    # against the read-back that said AT_TARGET (each axis within 1e-3 rad: 99.85 % measured at load 4),
    # not only the exact target (> 99.9 % when the robot has settled)
    assert result["accuracy"]["type_ii_robot_actual"]["mean"] > 99.0
    # the joints equal the Python API's mapping of the same estimated skeleton
    p = np.array([result["skeleton"]["joints"][n] for n in result["skeleton"]["joints"]])
    expected = map_skeleton(p).q_rad
    # the skeleton JSON is rounded to 1e-5 m; near-straight arms amplify that to ~1e-4 rad (0.01 deg)
    assert np.allclose(q_target, expected, atol=1e-3)
    assert set(result["timings_ms"]) >= {"estimate", "map", "plc", "total"}
    assert result["verdict"] == {"status": "ok", "basis": "estimate", "reasons": []}


def test_dry_run_needs_no_plc(person_image, capsys) -> None:
    rc, out, err = _run(capsys, str(person_image), "--dry-run")
    assert rc == 0, err
    assert "not sent" in out


def test_no_person_exits_3_and_sends_nothing(sim, capsys) -> None:
    rc, out, err = _run(capsys, str(DATA / "empty_grey.png"), "--plc", f"127.0.0.1:{sim.port}")
    assert rc == 3
    assert out == "" and "no person" in err and "Traceback" not in err
    assert np.allclose(sim.q_actual_rad(), 0.0)  # the robot never moved


@pytest.mark.parametrize("content", [b"", b"not an image at all", b"\x89PNG\r\n\x1a\n" + b"\0" * 20])
def test_bad_image_exits_2(sim, tmp_path, capsys, content) -> None:
    bad = tmp_path / "bad.png"
    bad.write_bytes(content)
    rc, out, err = _run(capsys, str(bad), "--plc", f"127.0.0.1:{sim.port}")
    assert rc == 2 and out == "" and "Traceback" not in err
    assert err.startswith("pose2robot run: error: ")


def test_bad_plc_address_exits_2(person_image, capsys) -> None:
    rc, _, err = _run(capsys, str(person_image), "--plc", "localhost")
    assert rc == 2 and "HOST:PORT" in err


def test_unreachable_plc_exits_4(person_image, capsys) -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, out, err = _run(capsys, str(person_image), "--plc", f"127.0.0.1:{port}", "--connect-timeout", "0.2")
    assert rc == 4 and out == "" and "unreachable" in err


def test_ack_never_arrives_exits_4(sim, person_image, capsys) -> None:
    sim.injection.ack_delay_s = math.inf
    rc, out, err = _run(capsys, str(person_image), "--plc", f"127.0.0.1:{sim.port}")
    assert rc == 4 and out == ""
    assert "Traceback" not in err
    assert np.allclose(sim.q_actual_rad(), 0.0)


def test_dry_run_with_a_person_box(person_image, capsys) -> None:
    """--box skips person finding; the transfer's skeleton is the estimator's answer for that box."""
    with PoseEstimator() as est:
        whole = est.estimate_file(person_image)
        (x0, y0), (x1, y1) = whole.keypoints_2d_px.min(axis=0), whole.keypoints_2d_px.max(axis=0)
        boxed = est.estimate_file(person_image, box=(x0, y0, x1, y1))
    rc, out, err = _run(capsys, str(person_image), "--dry-run", "--json", "--box", f"{x0},{y0},{x1},{y1}")
    assert rc == 0, err
    got = json.loads(out)["skeleton"]["joints"]
    assert np.allclose([got[n] for n in got], boxed.joints_body_m, atol=2e-5)
    rc, _, err = _run(capsys, str(person_image), "--dry-run", "--box", "5,5,1,1")
    assert rc == 2 and "x0 < x1" in err


# ---- --robot inmoov | nao: the robot PC's line protocol, against its emulator on loopback -------------------


@pytest.mark.parametrize("robot", ["inmoov", "nao"])
def test_line_robot_delivers_within_limits(robot, person_image, capsys) -> None:
    from pose2robot.robots import get_profile
    from pose2robot.robots.link.emulator import RobotEmulator

    profile = get_profile(robot)
    with RobotEmulator(profile, port=0) as emulator:
        rc, out, err = _run(
            capsys, str(person_image), "--robot", robot, "--plc", f"127.0.0.1:{emulator.port}", "--wait", "--json"
        )
        assert rc == 0, err
        result = json.loads(out)
        assert result["robot"]["name"] == robot and result["robot"]["order"] == list(profile.joint_names)
        q_target = np.array([result["robot"]["joints"][n] for n in profile.joint_names])
        assert not profile.limit_violations(q_target)
        assert emulator.refused_sets == 0 and emulator.accepted_sets >= 1  # every SET was inside the limits
        delivery = result["plc"]
        assert delivery["state"] == "AT_TARGET" and delivery["steps"] == emulator.accepted_sets
        q_actual = np.array([delivery["actual"][n] for n in profile.joint_names])
        assert np.allclose(q_actual, q_target, atol=1e-3) and np.allclose(emulator.q_actual, q_target, atol=1e-3)
        # the same targets as the profile's mapping of the estimated skeleton (JSON rounded to 1e-5 m)
        p = np.array([result["skeleton"]["joints"][n] for n in result["skeleton"]["joints"]])
        assert np.allclose(q_target, profile.map_skeleton(p).q_rad, atol=1e-3)
        assert result["accuracy"]["type_ii_robot_actual"]["mean"] == pytest.approx(
            result["accuracy"]["type_ii"]["mean"], abs=1.0
        )
        assert not emulator._armed  # close() released the robot (STOP): its watchdog will not latch a fault
    rc, out, err = _run(capsys, str(person_image), "--robot", robot, "--dry-run")
    assert rc == 0 and f"({robot})" in out and "not sent" in out


def test_line_robot_unreachable_exits_4(person_image, capsys) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, out, err = _run(capsys, str(person_image), "--robot", "nao", "--robot-address", f"127.0.0.1:{port}")
    assert rc == 4 and out == "" and "cannot connect" in err and "Traceback" not in err


# ---- the verdict: an uncertain pose is not sent without --confirm-uncertain ---------------------------------


@pytest.fixture(scope="module")
def half_person(tmp_path_factory) -> Path:
    """person_a.png cut to its top half: the shipped estimator still finds a person, with low confidences."""
    from PIL import Image

    from pose2robot.vision.image_io import read_image

    rgb = read_image(DATA / "person_a.png")
    path = tmp_path_factory.mktemp("verdict") / "person_a_top_half.png"
    Image.fromarray(rgb[: rgb.shape[0] // 2]).save(path)
    return path


def test_uncertain_pose_is_refused_and_nothing_reaches_the_plc(sim, half_person, capsys) -> None:
    rc, out, err = _run(capsys, str(half_person), "--plc", f"127.0.0.1:{sim.port}", "--json")
    assert rc == 5, err
    verdict = json.loads(out)["verdict"]  # the computed transfer is printed, with its verdict
    assert verdict["status"] == "uncertain"
    reason = next(r for r in verdict["reasons"] if r["cause"] == "low_confidence_joints")
    assert reason["measured"] < reason["threshold"] and reason["joints"]
    assert "plc" not in json.loads(out)
    assert err.startswith("pose2robot run: error: ") and "uncertain" in err and "--confirm-uncertain" in err
    assert "mean confidence" in err and reason["joints"][0] in err and "Traceback" not in err
    assert sim.writes == 0 and np.allclose(sim.q_actual_rad(), 0.0)  # nothing was written to the PLC


def test_confirmed_uncertain_pose_is_sent(sim, half_person, capsys) -> None:
    rc, out, err = _run(
        capsys, str(half_person), "--plc", f"127.0.0.1:{sim.port}", "--json", "--wait", "--confirm-uncertain"
    )
    assert rc == 0, err
    result = json.loads(out)
    assert result["verdict"]["status"] == "uncertain"  # still said, but sent as confirmed
    q_target = np.array([result["robot"]["joints"][n] for n in URDF_JOINT_NAMES])
    assert sim.writes >= 1 and result["plc"]["state"] == "AT_TARGET"
    assert _settles_at(sim, q_target)


def test_box_beside_the_person_is_uncertain(sim, person_image, capsys) -> None:
    """A --box that barely overlaps the person: the estimate lies outside it, the verdict says so."""
    with PoseEstimator() as est:
        kp = est.estimate_file(person_image).keypoints_2d_px
    x1, y0, y1 = float(kp[:, 0].max()), float(kp[:, 1].min()), float(kp[:, 1].max())
    box = f"{x1},{y0},{x1 + (y1 - y0)},{y1}"  # from the person's right-most keypoint outwards
    rc, out, err = _run(capsys, str(person_image), "--plc", f"127.0.0.1:{sim.port}", "--box", box)
    assert rc == 5 and "box" in err and "overlaps" in err
    assert "verdict: uncertain" in out and "not sent" in out
    assert sim.writes == 0


def test_line_robot_refuses_an_uncertain_pose(half_person, capsys) -> None:
    from pose2robot.robots import get_profile
    from pose2robot.robots.link.emulator import RobotEmulator

    with RobotEmulator(get_profile("nao"), port=0) as emulator:
        rc, _, err = _run(capsys, str(half_person), "--robot", "nao", "--plc", f"127.0.0.1:{emulator.port}")
        assert rc == 5 and "uncertain" in err
        assert emulator.accepted_sets == 0 and emulator.refused_sets == 0


def test_dry_run_of_an_uncertain_pose_says_so(half_person, capsys) -> None:
    rc, out, err = _run(capsys, str(half_person), "--dry-run")
    assert rc == 0, err
    assert "verdict: uncertain" in out and "mean confidence" in out


def test_default_backend_is_blazepose(person_image, capsys) -> None:
    """Without --backend, ``run`` estimates with BlazePose (the product's default, docs/vision.md)."""
    rc = main(["run", str(person_image), "--dry-run", "--json"])
    out, err = capsys.readouterr()
    assert rc in (0, 5), err  # BlazePose may call a synthetic render uncertain; the dry run says so either way
    assert json.loads(out)["skeleton"]["backend"] == "blazepose"


def test_ours_is_a_deprecated_alias_of_posenet(person_image, capsys) -> None:
    rc_ours, out_ours, _ = _run(capsys, str(person_image), "--dry-run", "--json", backend="ours")
    rc_posenet, out_posenet, _ = _run(capsys, str(person_image), "--dry-run", "--json")
    assert rc_ours == rc_posenet == 0
    assert json.loads(out_ours)["skeleton"] == json.loads(out_posenet)["skeleton"]
