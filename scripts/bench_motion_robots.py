"""Live BVH streaming to the InMoov / NAO robot-PC emulators over loopback (docs/motion.md, docs/robots.md).

The emulator (``pose2robot robot-sim --robot R``) and the sender (``pose2robot bvh-send``) run in their own
processes; the receiver, the warm-started mapping, the temporal pipeline and the line client run here, as
``pose2robot stream --listen ... --robot R --robot-address ...`` does. One run per robot and loop; prints JSON.

    python scripts/bench_motion_robots.py --seconds 20 --rate 120 [--take PATH]
    python scripts/bench_motion_robots.py --warm examples/wave.bvh \
        $(ls ../shared/data/mocap/*/*.bvh* | awk 'NR%20==0' | head -18)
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
            out["sent_step_limited"] = sink.step_limited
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


def bench_warm(files: list[Path]) -> list[dict[str, Any]]:
    """Stateless vs warm-started humanoid mapping on the takes: frames where a joint jumps > 1 rad between
    consecutive frames, refinements, and the warm mapping's time per frame (wall, ms)."""
    import time

    from pose2robot.motion.robot_mapping import WarmProfileMapping
    from pose2robot.robots import get_profile
    from pose2robot.sequences.bvh_stream import BvhFileSource

    out = []
    for robot in ("inmoov", "nao"):
        profile = get_profile(robot)
        warm = WarmProfileMapping(profile)
        jumps = {"stateless": 0, "warm": 0}
        times: list[float] = []
        frames = 0
        for f in files:
            prev: dict[str, np.ndarray | None] = {"stateless": None, "warm": None}
            with BvhFileSource(f, realtime=False) as src:
                for fr in src:
                    if fr.p_m is None:
                        continue
                    q_raw = profile.map_skeleton(fr.p_m).q_rad
                    t0 = time.perf_counter()
                    q_warm = warm(fr.p_m, prev["warm"])
                    times.append(time.perf_counter() - t0)
                    for key, q in (("stateless", q_raw), ("warm", q_warm)):
                        p = prev[key]
                        jumps[key] += int(p is not None and bool(np.any(np.abs(q - p) > 1.0)))
                        prev[key] = q
                    frames += 1
        ms = np.array(times) * 1e3
        stats = [round(float(np.median(ms)), 2), round(float(np.percentile(ms, 99)), 2), round(float(ms.max()), 2)]
        out.append({"robot": robot, "takes": len(files), "frames": frames, "jumps_over_1rad": jumps,
                    "refined_arms": warm.refined, "kept_seed": warm.kept_seed, "warm_ms_median_p99_max": stats,
                    "loadavg": round(os.getloadavg()[0], 2)})  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=120.0)
    ap.add_argument("--take", type=Path, default=SHARED_TAKE)
    ap.add_argument("--robots", default="inmoov,nao")
    ap.add_argument("--loops", default="pipelined,serial")
    ap.add_argument("--warm", nargs="*", type=Path, default=None,
                    help="instead: the warm-start comparison on these BVH files (docs/motion.md)")  # fmt: skip
    args = ap.parse_args()
    if args.warm is not None:
        for row in bench_warm(args.warm or [ROOT / "examples/wave.bvh"]):
            print(json.dumps(row), flush=True)
        return
    print(json.dumps({"take": args.take.name, "cpus": os.cpu_count()}))
    for robot in args.robots.split(","):
        for loop in args.loops.split(","):
            print(json.dumps(bench(robot, args.take, args.seconds, args.rate, loop == "serial")), flush=True)


if __name__ == "__main__":
    main()
