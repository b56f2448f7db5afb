"""Benchmark the PLC link on loopback: handshake round trip and sustained streaming rate.

    .venv/bin/python scripts/bench_plc.py                       # starts pose2robot plc-sim itself
    .venv/bin/python scripts/bench_plc.py --plc 127.0.0.1:5020  # an emulator / PLC already running

Reports (ms): a plain pymodbus FC16 + FC4 pair (baseline), the full ``send_targets`` handshake (FC4 read,
FC16 write, FC4 read(s) until ack_seq == cmd_seq), median and p99; then the rate (Hz) of back-to-back
``send_targets`` calls streaming a slow sine on every axis for ``--seconds``.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from pymodbus.client import ModbusTcpClient

from pose2robot.plc.client import PlcClient
from pose2robot.plc.codec import Command, encode_command
from pose2robot.plc.registers import IR_WORDS, CommandBits

log = logging.getLogger("bench_plc")


def _stats_ms(samples_s: list[float]) -> dict:
    a = np.asarray(samples_s) * 1e3
    return {
        "n": a.size,
        "median_ms": round(float(np.median(a)), 3),
        "p99_ms": round(float(np.percentile(a, 99)), 3),
    }


def bench_raw_pair(host: str, port: int, n: int) -> dict:
    """Plain FC16 (32 words) + FC4 (32 words), no handshake logic: the floor for one cycle."""
    client = ModbusTcpClient(host, port=port, retries=0, timeout=1.0)
    client.connect()
    words = encode_command(Command(np.zeros(14), 0, CommandBits(0), 0))  # cmd_seq 0: ignored by the PLC
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        client.write_registers(0, words, device_id=1)
        client.read_input_registers(0, count=IR_WORDS, device_id=1)
        times.append(time.perf_counter() - t0)
    client.close()
    return _stats_ms(times)


def bench_stream(plc: PlcClient, seconds: float) -> dict:
    t0 = time.perf_counter()
    n, rtts = 0, []
    while (t := time.perf_counter() - t0) < seconds:
        q = np.full(14, 0.2 * np.sin(2 * np.pi * 0.5 * t))  # ≤ 36°/s: far below the axis speeds and step limit
        rtts.append(plc.send_targets(q).round_trip_s)
        n += 1
    elapsed = time.perf_counter() - t0
    return {"commands": n, "seconds": round(elapsed, 3), "rate_hz": round(n / elapsed, 1)} | {
        "write_to_ack": _stats_ms(rtts)
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plc", help="HOST:PORT of a running PLC/emulator (default: start plc-sim)")
    ap.add_argument("-n", type=int, default=2000, help="round trips per measurement")
    ap.add_argument("--seconds", type=float, default=5.0, help="streaming duration")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    proc = None
    if args.plc:
        host, port = args.plc.rsplit(":", 1)[0], int(args.plc.rsplit(":", 1)[1])
    else:
        cmd = [sys.executable, "-m", "pose2robot", "plc-sim", "--port", "0"]
        proc = subprocess.Popen(cmd, cwd=Path(__file__).resolve().parents[1], stdout=subprocess.PIPE, text=True)
        line = proc.stdout.readline()
        host, port = "127.0.0.1", int(line.split()[3].rsplit(":", 1)[1])
    try:
        report = {"raw_fc16_fc4": bench_raw_pair(host, int(port), args.n)}
        with PlcClient(host, int(port)) as plc:
            plc.send_targets(np.zeros(14))
            report["send_targets_handshake"] = _stats_ms(
                [_timed(plc.send_targets, np.full(14, 0.01 * (k % 2))) for k in range(args.n)]
            )
            report["streaming"] = bench_stream(plc, args.seconds)
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=5)
    print(json.dumps(report, indent=2))
    return 0


def _timed(fn, *a) -> float:
    t0 = time.perf_counter()
    fn(*a)
    return time.perf_counter() - t0


if __name__ == "__main__":
    sys.exit(main())
