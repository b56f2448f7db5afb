"""The stream page in headless Chromium while a stream drives the emulated robot: it says so, with the
frame rate and the missed deadlines (uvicorn on loopback, the PLC emulator, a BVH sender)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pose2robot.plc.emulator import PlcEmulator
from pose2robot.plc.safety import SafetyConfig
from pose2robot.sequences.bvh_stream import send_bvh
from pose2robot.service.app import create_app
from pose2robot.service.config import ServiceConfig

from .browser import CHROMIUM, Dom, ServerThread, artifacts_dir, chromium
from .helpers import AUTH, TOKEN

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed: apt-get install -y chromium"),
]
WALK = Path(__file__).parents[1] / "data" / "bandai_style_walk.bvh"


def test_stream_page_shows_the_robot_driven_by_the_stream() -> None:
    import httpx

    # The page is under test, not the cell's timing: a sender or loop stalled for > 1 s on a loaded machine
    # (two Chromium launches beside it) would trip the PLC watchdog and end the stream (a PLC fault ending
    # the stream: tests/service/test_api_stream_robot.py), so this cell allows 5 s stalls, 2 s acks.
    with PlcEmulator(port=0, safety=SafetyConfig(watchdog_fault_s=5.0)) as sim:
        app = create_app(ServiceConfig(plc=("127.0.0.1", sim.port), token=TOKEN, plc_ack_timeout_s=2.0))
        with ServerThread(app) as url:
            r = httpx.post(f"{url}/api/stream/start", json={"listen_port": 0, "mapping": "euler", "robot": True},
                           headers=AUTH)  # fmt: skip
            assert r.status_code == 200, r.text
            port = int(r.json()["listen"].rsplit(":", 1)[1])

            def send() -> None:
                try:
                    send_bvh(WALK, "127.0.0.1", port, rate_hz=60, duration_s=60.0)
                except Exception:  # noqa: BLE001 - the receiver closes when the stream stops
                    pass

            threading.Thread(target=send, daemon=True).start()
            q0 = sim.q_actual_rad().copy()
            deadline = time.monotonic() + 20
            while np.max(np.abs(sim.q_actual_rad() - q0)) < 0.05 and time.monotonic() < deadline:
                time.sleep(0.05)
            dom = Dom(chromium(url + "/static/stream.html", "--dump-dom", budget_ms=3000))
            chromium(url + "/static/stream.html", f"--screenshot={artifacts_dir() / 'stream_page.png'}",
                     width=760, height=720, budget_ms=3000)  # fmt: skip
            status = httpx.get(f"{url}/api/stream/status").json()
            httpx.post(f"{url}/api/stream/stop", headers=AUTH)
    robot = dom.text["robot-status"]
    assert "DRIVEN by the stream" in robot and f"127.0.0.1:{sim.port}" in robot, (robot, status)
    figures = dom.text["figures"]
    assert figures.startswith("running") and "frames/s" in figures and "missed deadlines" in figures, figures
    assert status["robot"]["drives"] and status["state"] == "running"
