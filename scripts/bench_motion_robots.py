"""Live BVH streaming to the InMoov / NAO robot-PC emulators over loopback (docs/motion.md, docs/robots.md).

The emulator (``pose2robot robot-sim --robot R``) and the sender (``pose2robot bvh-send``) run in their own
processes; the receiver, the warm-started mapping, the temporal pipeline and the line client run here, as
``pose2robot stream --listen ... --robot R --robot-address ...`` does. One run per robot and loop; prints JSON.

    python scripts/bench_motion_robots.py --seconds 20 --rate 120 [--take PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_WAVE = "data/mocap/bandai_namco_ds2_subset/dataset-2_wave-right-hand_normal_001.bvh.gz"
#: The YuMi benchmark's take (scripts/bench_motion.py), from ../shared of the checkout or of its main tree.
SHARED_TAKE = next((p / "shared" / _WAVE for p in (ROOT.parent, ROOT.parents[1]) if (p / "shared" / _WAVE).exists()),
                   ROOT / "examples/wave.bvh")  # fmt: skip


def bench(robot: str, take: Path, seconds: float, rate: float, serial: bool) -> dict:
    from pose2robot.motion.limits import motion_limits
    from pose2robot.motion.live import LinkSink, run_live, run_live_pipelined
    from pose2robot.motion.robot_mapping import sequence_mapper
    from pose2robot.robots import get_profile
    from pose2robot.sequences.bvh_stream import BvhStreamSource

    env = dict(os.environ)
    sim = subprocess.Popen([sys.executable, "-m", "pose2robot", "robot-sim", "--robot", robot, "--port", "0"],
                           stdout=subprocess.PIPE, text=True, env=env)  # fmt: skip
    try:
        assert sim.stdout is not None
        port = int(sim.stdout.readline().split(" on ", 1)[1].split()[0].rsplit(":", 1)[1])
        profile = get_profile(robot)
        source = BvhStreamSource("127.0.0.1", 0)
        with source, profile.client("127.0.0.1", port) as client:
            sender = subprocess.Popen([sys.executable, "-m", "pose2robot", "bvh-send", str(take), "--to",
                                       f"127.0.0.1:{source.port}", "--rate", str(rate), "--duration", str(seconds)],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)  # fmt: skip
            sink = LinkSink(client)
            q0 = sink.q_actual_rad()
            mapper = sequence_mapper(robot, q_initial_rad=q0)
            load_before = os.getloadavg()
            loop = run_live if serial else run_live_pipelined
            result = loop(source, lambda: source.frame_time_s, mapper, sink, q0, motion_limits(robot),
                          keep_commands=True)  # fmt: skip
            sender.wait(timeout=30)
            out: dict[str, Any] = {"robot": robot, "loop": "serial" if serial else "pipelined", **result.summary()}
            out["lost_frames_by_counter"] = source.stats.lost
            out["sets_acknowledged"] = client.sent_sets
            q = np.array(result.q_commands_rad)
            limits = motion_limits(robot)
            out["commands_outside_limits"] = int(np.sum((q < limits.lower_rad) | (q > limits.upper_rad)))
            dt = 1.0 / rate
            out["max_step_over_vmax_dt"] = round(
                float(np.max(np.abs(np.diff(q, axis=0)) / (limits.v_max_rad_s * dt))), 4
            )
            out["warm_start_refined_arms"] = getattr(mapper.mapping, "refined", None)
            out["loadavg_before_after"] = [round(load_before[0], 2), round(os.getloadavg()[0], 2)]
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=120.0)
    ap.add_argument("--take", type=Path, default=SHARED_TAKE)
    ap.add_argument("--robots", default="inmoov,nao")
    ap.add_argument("--loops", default="pipelined,serial")
    args = ap.parse_args()
    print(json.dumps({"take": args.take.name, "cpus": os.cpu_count()}))
    for robot in args.robots.split(","):
        for loop in args.loops.split(","):
            print(json.dumps(bench(robot, args.take, args.seconds, args.rate, loop == "serial")), flush=True)


if __name__ == "__main__":
    main()
