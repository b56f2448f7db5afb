"""``pose2robot serve`` as a user runs it: a subprocess on a free port, with the PLC emulator."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import httpx
import pytest

from .helpers import AUTH, TOKEN
from .test_api_robot import free_port


def serve(*args: str, env_token: str | None = TOKEN) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "POSE2ROBOT_TOKEN"}
    if env_token is not None:
        env["POSE2ROBOT_TOKEN"] = env_token
    return subprocess.Popen(
        [sys.executable, "-m", "pose2robot", "serve", *args],
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def wait_ready(proc: subprocess.Popen, url: str) -> None:
    line = proc.stdout.readline()
    assert line.startswith("pose2robot serve: http://"), (line, proc.stderr.read() if proc.poll() else "")
    for _ in range(200):
        try:
            httpx.get(url + "/api/health", timeout=1.0)
            return
        except httpx.TransportError:
            if proc.poll() is not None:
                pytest.fail(f"serve exited {proc.returncode}: {proc.stderr.read()}")
            time.sleep(0.05)
    pytest.fail("serve did not answer /api/health")


def test_serve_with_plc_and_token(sim):
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = serve("--backend", "none", "--port", str(port), "--plc", f"127.0.0.1:{sim.port}")
    try:
        wait_ready(proc, url)
        health = httpx.get(url + "/api/health").json()
        assert health["robot_control"] is True and health["plc"]["address"] == f"127.0.0.1:{sim.port}"
        assert health["estimator"]["loaded"] is False and "--backend none" in health["estimator"]["error"]
        body = {"joints": {"left_elbow": {"euler_deg": [0, -45, 0]}}}
        assert httpx.put(url + "/api/twin?send=true", json=body).status_code == 401
        r = httpx.put(url + "/api/twin?send=true", json=body, headers=AUTH, timeout=10)
        assert r.status_code == 200, r.text
        assert r.json()["transfer"]["plc"]["state"] == "AT_TARGET"
        assert httpx.get(url + "/").text.startswith("<!doctype html>")
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_serve_refuses_bad_options(tmp_path):
    empty = tmp_path / "token.txt"
    empty.write_text("\n")
    for args, words in ((["--token-file", str(empty)], "token file"), (["--plc", "nohost"], "HOST:PORT")):
        proc = serve("--backend", "none", "--port", str(free_port()), *args, env_token=None)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 2 and words in err and "Traceback" not in err, err
