"""`pose2robot plc-sim` and `pose2robot send` as subprocesses: output, exit codes (0 / 2 / 4)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pose2robot.plc.emulator import PlcEmulator
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES, YumiJoint

from .helpers import wait_until

REPO = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "pose2robot"]
TARGET = np.deg2rad([40, -70, 25, 15, 60, 30, -20, -40, -70, -25, 15, -60, 30, 20])


def start_sim(*extra: str) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([*CLI, "plc-sim", "--port", "0", *extra], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    line = proc.stdout.readline()
    assert "listening on" in line, line + proc.stderr.read()
    return proc, int(line.split()[3].rsplit(":", 1)[1])


def stop_sim(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGTERM)
    return proc.wait(timeout=5)


@pytest.fixture(scope="module")
def sim_port():
    proc, port = start_sim()
    yield port
    assert stop_sim(proc) == 0  # SIGTERM is a clean shutdown


def send(*args: str, timeout: float = 20) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, "send", *args], cwd=REPO, text=True, capture_output=True, timeout=timeout)


def joints_file(tmp_path: Path, q, whole_map_output: bool = True, name: str = "joints.json") -> Path:
    robot = {
        "joints": dict(zip(URDF_JOINT_NAMES, map(float, q), strict=True)),
        "order": list(URDF_JOINT_NAMES),
    }
    path = tmp_path / name
    path.write_text(json.dumps({"robot": robot, "human": {}} if whole_map_output else robot))
    return path


def test_send_map_output_json(tmp_path, sim_port):
    res = send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{sim_port}", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["delivered"] and out["ack_seq"] == out["cmd_seq"] and out["state"] == "AT_TARGET"
    actual = np.array([out["actual"][n] for n in URDF_JOINT_NAMES])
    np.testing.assert_allclose(actual, TARGET, atol=1e-3)


def test_send_robot_object_text(tmp_path, sim_port):
    q = TARGET / 2
    res = send("--joints", str(joints_file(tmp_path, q, whole_map_output=False)), "--plc", f"127.0.0.1:{sim_port}")
    assert res.returncode == 0, res.stderr
    assert "delivered cmd_seq" in res.stdout and "AT_TARGET" in res.stdout
    assert f"{np.rad2deg(q[YumiJoint.J4_L]):9.3f}°" in res.stdout


@pytest.mark.parametrize(
    "content, message",
    [
        ("not json", "not valid JSON"),
        (json.dumps({"joints": {"yumi_joint_1_l": 0.0}}), "missing joints"),
        (json.dumps({"joints": dict.fromkeys(URDF_JOINT_NAMES, "x")}), "must be finite numbers"),
        (
            json.dumps({"joints": dict.fromkeys(URDF_JOINT_NAMES, 0.0) | {"yumi_joint_5_r": 3.0}}),
            "yumi_joint_5_r",
        ),
    ],
)
def test_send_bad_input_exits_2(tmp_path, sim_port, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    res = send("--joints", str(path), "--plc", f"127.0.0.1:{sim_port}")
    assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr


def test_send_bad_plc_address_exits_2(tmp_path):
    res = send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", "localhost")
    assert res.returncode == 2 and "HOST:PORT" in res.stderr


def test_send_unreachable_exits_4(tmp_path, sim_port):
    res = send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{sim_port ^ 1}",
               "--connect-timeout", "0.3")  # fmt: skip
    assert res.returncode == 4 and "unreachable" in res.stderr and "Traceback" not in res.stderr


def test_send_never_acknowledged_exits_4(tmp_path):
    proc, port = start_sim("--never-ack")
    try:
        res = send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{port}", "--timeout", "0.5")
    finally:
        assert stop_sim(proc) == 0
    assert res.returncode == 4 and "did not acknowledge" in res.stderr


def test_send_to_faulted_plc_exits_4_even_after_reset(tmp_path):
    proc, port = start_sim("--reject", "ROBOT_FAULT")
    try:
        res = send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{port}")
        assert res.returncode == 4 and "robot controller reported a fault" in res.stderr and "--reset" in res.stderr
        res = send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{port}", "--reset")
        assert res.returncode == 4  # the injected fault persists: reset clears it, the next command re-faults
    finally:
        assert stop_sim(proc) == 0


def test_example_script_runs():
    cmd = [sys.executable, "examples/plc_send_pose.py"]
    res = subprocess.run(cmd, cwd=REPO, text=True, capture_output=True, timeout=30)
    assert res.returncode == 0, res.stderr
    assert "delivered cmd_seq" in res.stderr and "yumi_joint_6_r   20.000°" in res.stderr


def stop(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, "stop", *args], cwd=REPO, text=True, capture_output=True, timeout=20)


def test_stop_is_acknowledged(sim_port):
    res = stop("--plc", f"127.0.0.1:{sim_port}", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["stopped"] and out["fault"] is None and out["ack_seq"] >= 1 and out["state"] == "IDLE"
    assert set(out["actual"]) == set(URDF_JOINT_NAMES)
    res = stop("--plc", f"127.0.0.1:{sim_port}")
    assert res.returncode == 0 and "stop acknowledged" in res.stdout


def test_stop_of_a_faulted_plc_reports_the_fault_and_unreachable_exits_4(tmp_path):
    proc, port = start_sim("--reject", "ROBOT_FAULT")
    try:
        assert send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{port}").returncode == 4
        res = stop("--plc", f"127.0.0.1:{port}")
        assert res.returncode == 0 and "already stopped by its fault" in res.stdout, res.stderr
    finally:
        assert stop_sim(proc) == 0
    res = stop("--plc", f"127.0.0.1:{port}", "--connect-timeout", "0.3")
    assert res.returncode == 4 and "unreachable" in res.stderr and "Traceback" not in res.stderr


def test_send_to_a_slow_robot_finishes_within_its_budget(tmp_path):
    """Issue 13 item 7: 30° on axis 1 at --speed-scale 0.1 takes 1.7 s; the old budget was 1.25 s."""
    proc, port = start_sim("--speed-scale", "0.1")
    q = np.zeros(14)
    q[YumiJoint.J1_L] = np.deg2rad(30)
    try:
        res = send("--joints", str(joints_file(tmp_path, q)), "--plc", f"127.0.0.1:{port}", "--json")
    finally:
        assert stop_sim(proc) == 0
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["state"] == "AT_TARGET"


def test_plc_restart_mid_send_exits_4_state_changed(tmp_path):
    """Issue 13 item 3: was exit 2 "would move 57° in one command"."""
    sim = PlcEmulator(port=0, speed_scale=0.5).start()
    restarted: list[PlcEmulator] = []
    q = np.zeros(14)
    q[YumiJoint.J1_L] = np.deg2rad(150)
    proc = subprocess.Popen([*CLI, "send", "--joints", str(joints_file(tmp_path, q)), "--plc",
                             f"127.0.0.1:{sim.port}", "--connect-timeout", "5"], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        assert wait_until(lambda: sim.q_actual_rad()[YumiJoint.J1_L] > np.deg2rad(45), timeout_s=30.0)
        sim.stop()
        restarted.append(PlcEmulator(port=sim.port).start())
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
        for s in [sim, *restarted]:
            s.stop()
    assert proc.returncode == 4, stderr
    assert "state changed underneath" in stderr and "Traceback" not in stderr


def reset(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, "reset", *args], cwd=REPO, text=True, capture_output=True, timeout=20)


def test_reset_clears_a_latched_fault_and_leaves_a_healthy_plc_alone(tmp_path):
    """`pose2robot reset`: the remedy the CLI names for a latched fault (before: "call reset() first")."""
    proc, port = start_sim("--reject", "ROBOT_FAULT")
    try:
        assert send("--joints", str(joints_file(tmp_path, TARGET)), "--plc", f"127.0.0.1:{port}").returncode == 4
        res = reset("--plc", f"127.0.0.1:{port}", "--json")
        assert res.returncode == 0, res.stderr
        out = json.loads(res.stdout)
        assert out["was_faulted"] is True and out["fault"] is None
        res = reset("--plc", f"127.0.0.1:{port}")
        assert res.returncode == 0 and "no fault to clear" in res.stdout, res.stderr
    finally:
        assert stop_sim(proc) == 0


def test_a_joint_at_1e308_is_refused_before_connecting_with_one_clear_line(tmp_path):
    """Before: 1e308 rad overflowed the float32 cast (a numpy RuntimeWarning on stderr) and was reported
    as "is inf", after a connection attempt; now the value itself is named, before any connection."""
    q = np.zeros(14)
    q[YumiJoint.J1_L] = 1e308
    res = send("--joints", str(joints_file(tmp_path, q)), "--plc", "127.0.0.1:1", "--connect-timeout", "0.3")
    assert res.returncode == 2, res.stderr
    [line] = res.stderr.splitlines()
    assert "yumi_joint_1_l = 1e+308 rad is outside" in line
    assert "inf" not in line and "unreachable" not in line
