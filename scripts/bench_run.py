"""Benchmark `pose2robot run`'s path: decoded image -> skeleton -> twin -> YuMi -> PLC acknowledgement.

    python scripts/bench_run.py [--images tests/data/vision] [-n 200] [--plc HOST:PORT]

Starts `pose2robot plc-sim` in a subprocess on a free port (unless --plc is given), connects once, first
moves the robot to each image's pose (so later sends are small, as in teleoperation), then times each
full cycle in-process: estimate + map + `move_to` until the PLC acknowledges the final target. Prints
median and p99 per stage (ms) and the 1-minute load average (a shared machine scales every figure).
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pose2robot.errors import NoPersonDetected
from pose2robot.pipeline import Pipeline, deliver
from pose2robot.plc.client import PlcClient
from pose2robot.vision.estimator import PoseEstimator
from pose2robot.vision.image_io import read_image

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=Path, default=REPO / "tests" / "data" / "vision")
    ap.add_argument("-n", type=int, default=200, help="timed cycles")
    ap.add_argument("--plc", default=None, help="HOST:PORT of a running PLC (default: start plc-sim)")
    args = ap.parse_args()
    images = [read_image(p) for p in sorted(args.images.glob("person_*.png"))]
    sim = None
    if args.plc is None:
        port = _free_port()
        sim = subprocess.Popen(
            [sys.executable, "-m", "pose2robot", "plc-sim", "--port", str(port)], stdout=subprocess.PIPE, text=True
        )
        sim.stdout.readline()  # "plc-sim listening on ..."
        host = "127.0.0.1"
    else:
        host, _, p = args.plc.rpartition(":")
        port = int(p)
    try:
        with PoseEstimator() as est, PlcClient(host, port) as plc:
            pipe = Pipeline(est)
            found = []
            for im in images:
                try:
                    found.append((im, pipe.from_image(im)))
                except NoPersonDetected:
                    continue
            if not found:
                raise SystemExit("the estimator finds no person in any of the images")
            image, first = found[0]
            plc.move_to(first.mapping.q_rad, wait=True)
            stages: dict[str, list[float]] = {}
            for i in range(args.n):
                t0 = time.perf_counter()
                t = deliver(pipe.from_image(image), plc)
                total = (time.perf_counter() - t0) * 1e3
                for k, v in {**t.timings_ms, "image_to_ack": total}.items():
                    stages.setdefault(k, []).append(v)
                del i
        print(f"{args.n} cycles, load average {os.getloadavg()[0]:.2f} (2 cores)")
        for k, v in stages.items():
            print(f"  {k:14s} median {np.median(v):7.2f} ms   p99 {np.percentile(v, 99):7.2f} ms")
    finally:
        if sim is not None:
            sim.terminate()
            sim.wait(5)


if __name__ == "__main__":
    main()
