"""The live stream through the service: start, frames from a BVH sender, status with the twins, stop."""

from __future__ import annotations

import threading
import time
from pathlib import Path

from pose2robot.sequences.bvh import load_bvh
from pose2robot.sequences.bvh_stream import send_bvh

from .helpers import AUTH

WALK = Path(__file__).parents[1] / "data" / "bandai_style_walk.bvh"


def _wait(client, states: tuple[str, ...], timeout_s: float = 20.0) -> dict:  # noqa: ANN001
    deadline = time.monotonic() + timeout_s
    while True:
        s = client.get("/api/stream/status").json()
        if s["state"] in states or time.monotonic() > deadline:
            return s
        time.sleep(0.05)


def test_stream_start_receive_status_and_stop(client) -> None:  # noqa: ANN001
    assert client.get("/api/stream/status").json() == {"state": "idle"}
    assert client.post("/api/stream/start", json={"listen_port": 0}).status_code == 401  # needs the token
    r = client.post("/api/stream/start", json={"listen_port": 0, "mapping": "euler"}, headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "waiting"
    port = int(r.json()["listen"].rsplit(":", 1)[1])
    assert client.post("/api/stream/start", json={"listen_port": 0}, headers=AUTH).status_code == 409
    _, motion, _ = load_bvh(WALK)
    sender = threading.Thread(target=send_bvh, args=(WALK, "127.0.0.1", port), kwargs={"rate_hz": 200})
    sender.start()
    sender.join(timeout=20)
    s = _wait(client, ("ended", "failed"))
    assert s["state"] == "ended", s
    assert s["frames"] == len(motion) and s["lost_frames"] == 0 and s["mapping"] == "euler"
    assert len(s["human_twin_m"]) == 15 and set(s["robot_arms_m"]) == {"left", "right"}
    assert len(s["joints_rad"]) == 14
    # a new stream can start once the old one ended; stop wakes a receiver still waiting for a sender
    r = client.post("/api/stream/start", json={"listen_port": 0}, headers=AUTH)
    assert r.status_code == 200
    t0 = time.monotonic()
    r = client.post("/api/stream/stop", headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "stopped" and time.monotonic() - t0 < 5.0


def test_stream_bad_requests(client) -> None:  # noqa: ANN001
    assert client.post("/api/stream/stop", headers=AUTH).status_code == 404
    assert client.post("/api/stream/start", json={"listen_port": 70000}, headers=AUTH).status_code == 422
    assert client.post("/api/stream/start", json={"mapping": "nope"}, headers=AUTH).status_code == 422
    r = client.post("/api/stream/start", json={"listen_host": "192.0.2.1", "listen_port": 0}, headers=AUTH)
    assert r.status_code == 400 and "cannot listen" in r.text


def test_stream_page_is_served_with_its_script(client) -> None:  # noqa: ANN001
    page = client.get("/static/stream.html")
    assert page.status_code == 200 and '<script src="/static/stream.js">' in page.text
    assert "script-src 'self'" in page.headers["content-security-policy"]
    assert "/api/stream/status" in client.get("/static/stream.js").text
