"""Live BVH stream through the service to the InMoov / NAO robot-PC emulators (docs/service.md, "Live stream
to the robot"): the app in Starlette's TestClient (``serve --robot R`` equivalent), ``pose2robot robot-sim``
and ``pose2robot bvh-send`` as separate processes on loopback, ``POST /api/stream/start {"robot": true}``;
waits for the sender's END and prints the stream's accounting as JSON, one run per robot.

    python scripts/bench_service_stream_robots.py --seconds 15 --rate 120 [--robots inmoov nao] [--take PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TOKEN = "bench-token-0123456789"


def bench(robot: str, take: Path, seconds: float, rate: float) -> dict[str, Any]:
    from fastapi.testclient import TestClient

    from pose2robot.service.app import create_app
    from pose2robot.service.config import ServiceConfig

    env = dict(os.environ)
    sim = subprocess.Popen([sys.executable, "-m", "pose2robot", "robot-sim", "--robot", robot, "--port", "0"],
                           stdout=subprocess.PIPE, text=True, env=env)  # fmt: skip
    try:
        assert sim.stdout is not None
        port = int(sim.stdout.readline().split(" on ", 1)[1].split()[0].rsplit(":", 1)[1])
        app = create_app(ServiceConfig(plc=("127.0.0.1", port), token=TOKEN, robot=robot))
        auth = {"Authorization": f"Bearer {TOKEN}"}
        with TestClient(app) as client:
            r = client.post("/api/stream/start", json={"listen_port": 0, "robot": True}, headers=auth)
            r.raise_for_status()
            listen = r.json()["listen"]
            load_before = os.getloadavg()
            send = [sys.executable, "-m", "pose2robot", "bvh-send", str(take), "--to", listen, "--rate", str(rate),
                    "--duration", str(seconds)]  # fmt: skip
            sender = subprocess.Popen(send, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
            sent = sender.communicate(timeout=seconds + 60)[0].strip()
            deadline = time.monotonic() + 30
            while client.get("/api/stream/status").json()["state"] not in ("ended", "failed", "stopped"):
                if time.monotonic() > deadline:
                    break
                time.sleep(0.1)
            status = client.get("/api/stream/status").json()
            stream = app.state.live_stream
            health = client.get("/api/robot/state").json()
        out: dict[str, Any] = {"robot": robot, "state": status["state"], "error": status["error"]}
        out.update(stream.counter.summary())
        out["lost_frames"] = status["lost_frames"]
        out["commands_acknowledged"] = status["robot"]["commands"]
        out["heartbeats"] = status["robot"]["heartbeats"]
        out["step_limited"] = status["robot"]["step_limited"]
        out["rate_limited_frames"] = status["rate_limited_frames"]
        out["robot_state_after"] = health["state"]
        out["sender"] = sent
        out["loadavg_before_after"] = [round(load_before[0], 2), round(os.getloadavg()[0], 2)]
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--rate", type=float, default=120.0)
    ap.add_argument("--robots", nargs="+", default=["inmoov", "nao"], choices=["inmoov", "nao"])
    ap.add_argument("--take", type=Path, default=ROOT / "examples" / "wave.bvh")
    args = ap.parse_args()
    for robot in args.robots:
        print(json.dumps(bench(robot, args.take, args.seconds, args.rate)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
