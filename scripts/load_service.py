"""Load test of the HTTP service: N concurrent clients x M photo uploads against ``pose2robot serve``.

Starts ``pose2robot plc-sim`` (PLC emulator) and ``pose2robot serve`` (with the shipped estimator, a
random token and the emulator as its PLC) as subprocesses on free loopback ports, then runs the clients in
threads of this process, each with its own HTTP connection, uploading the photo(s) in turn (``--send``:
every upload also drives the robot, ``?send=true``). Prints errors by status, client-side latency p50 /
p90 / p99 / max, throughput, and the server's own per-stage timings (median). Not a test: numbers depend
on the machine.

    python scripts/load_service.py --clients 8 --uploads 100 [--send] [--image photo.jpg ...]
"""

from __future__ import annotations

import argparse
import collections
import json
import logging
import os
import secrets
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from pose2robot.service.app import STATIC_DIR

log = logging.getLogger("load_service")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(args: list[str], env: dict[str, str], ready: str) -> tuple[subprocess.Popen, str]:
    """Start ``pose2robot ARGS`` and return it with its first stdout line (which must start ``ready``)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "pose2robot", *args],
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
    )
    line = proc.stdout.readline()
    if not line.startswith(ready):
        proc.kill()
        raise SystemExit(f"pose2robot {args[0]} did not start (got {line!r})")
    return proc, line


def wait_health(url: str, timeout_s: float = 120.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            return httpx.get(url + "/api/health", timeout=2.0).json()
        except httpx.TransportError:
            time.sleep(0.2)
    raise SystemExit(f"{url} did not answer /api/health within {timeout_s} s")


def client(url: str, images: list[tuple[str, bytes]], n: int, send: bool, token: str, out: list) -> None:
    headers = {"Authorization": f"Bearer {token}"}
    with httpx.Client(base_url=url, timeout=120.0, headers=headers) as http:
        for i in range(n):
            name, data = images[i % len(images)]
            t0 = time.perf_counter()
            try:
                r = http.post("/api/transfers", params={"send": str(send).lower()}, files={"image": (name, data)})
                status, body = (
                    r.status_code,
                    (r.json() if r.headers.get("content-type", "").startswith("application/json") else {}),
                )
            except httpx.HTTPError as exc:
                status, body = f"transport: {type(exc).__name__}", {}
            out.append(
                (
                    time.perf_counter() - t0,
                    status,
                    body.get("timings_ms", {}),
                    (body.get("error") or {}).get("message"),
                )
            )


def report(results: list, wall_s: float, clients: int) -> dict:
    lat_ms = np.array([r[0] for r in results]) * 1e3
    statuses = collections.Counter(r[1] for r in results)
    ok = [r for r in results if r[1] == 200]
    stages = collections.defaultdict(list)
    for _, _, timings, _ in ok:
        for k, v in timings.items():
            stages[k].append(v)
    errors = collections.Counter(r[3] for r in results if r[1] != 200)
    return {
        "requests": len(results),
        "clients": clients,
        "ok": len(ok),
        "errors": len(results) - len(ok),
        "statuses": {str(k): v for k, v in statuses.items()},
        "error_messages": dict(errors.most_common(5)),
        "latency_ms": {
            q: round(float(np.percentile(lat_ms, p)), 1)
            for q, p in (("p50", 50), ("p90", 90), ("p99", 99), ("max", 100))
        },
        "throughput_per_s": round(len(results) / wall_s, 2),
        "wall_s": round(wall_s, 2),
        "server_stage_median_ms": {k: round(float(np.median(v)), 2) for k, v in stages.items()},
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--clients", type=int, default=8)
    p.add_argument("--uploads", type=int, default=100, help="uploads per client")
    p.add_argument("--image", type=Path, action="append", help="photo(s) to upload (default: the demo photo)")
    p.add_argument("--send", action="store_true", help="also drive the robot (PLC emulator) on every upload")
    p.add_argument("--backend", default="ours", help="estimator backend of the server (default ours)")
    p.add_argument("--json", type=Path, help="also write the summary to this file")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)
    images = [(path.name, path.read_bytes()) for path in (args.image or [Path(STATIC_DIR) / "demo.jpg"])]
    token = secrets.token_urlsafe(24)
    env = dict(os.environ, POSE2ROBOT_TOKEN=token)
    plc, line = start(["plc-sim", "--port", "0"], env, "plc-sim listening on")
    plc_address = line.split()[3]
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    server, _ = start(
        ["serve", "--port", str(port), "--plc", plc_address, "--backend", args.backend],
        env,
        "pose2robot serve:",
    )
    try:
        health = wait_health(url)
        log.info("server %s: estimator %s, PLC %s", url, health["estimator"], plc_address)
        client(url, images, 2, args.send, token, [])  # warm up (first inference, first move)
        results: list = []
        threads = [
            threading.Thread(target=client, args=(url, images, args.uploads, args.send, token, results))
            for _ in range(args.clients)
        ]
        t0 = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        summary = report(results, time.perf_counter() - t0, args.clients)
        summary["send"] = args.send
        print(json.dumps(summary, indent=2))
        if args.json:
            args.json.write_text(json.dumps(summary, indent=2) + "\n")
    finally:
        for proc in (server, plc):
            proc.terminate()
            proc.wait(timeout=10)
    return 0 if summary["errors"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
