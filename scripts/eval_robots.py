"""Measure the robot profiles: FK vs references, mapping over real mocap, emulator round trip and rate.

    python scripts/eval_robots.py --mocap ../shared/data/mocap --stride 20 --out runs/eval_robots

Per robot (yumi, inmoov, nao), over every ``stride``-th frame of every take: limit violations, NaN, share
reachable (no arm joint held at a limit), median arm direction error where reachable (upper arm and
forearm, both arms), type II mean, mapping time per pose (``map_twin`` only: the twin correction is shared
and timed once). FK: max position/rotation error over every link of the reference samples (tests/data
copies). Transport (InMoov, NAO): loopback emulator, ``--commands`` back-to-back acknowledged SETs.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from pose2robot.errors import Pose2RobotError
from pose2robot.robots import ROBOTS, get_profile
from pose2robot.robots.link.client import RobotLinkClient
from pose2robot.robots.link.emulator import RobotEmulator
from pose2robot.sequences.mocap import load_mocap
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.kinematics import KinematicTree

REPO = Path(__file__).resolve().parents[1]


def fk_errors() -> dict[str, dict[str, float]]:
    out = {}
    for robot in ("nao", "inmoov"):
        tree = KinematicTree.load(REPO / "models" / robot / f"{robot}.urdf")
        samples = json.loads((REPO / "tests" / "data" / f"{robot}_fk_samples.json").read_text())["samples"]
        pos = rot = 0.0
        for s in samples:
            poses = tree.fk(s["q_actuated"])
            inv = np.linalg.inv(poses["base_link"])
            for link, T in s["T_ref_link_3x4"].items():
                d = (inv @ poses[link])[:3] - np.array(T)
                pos, rot = max(pos, float(np.abs(d[:, 3]).max())), max(rot, float(np.abs(d[:, :3]).max()))
        out[robot] = {"max_position_error_mm": pos * 1e3, "max_rotation_entry_error": rot, "samples": len(samples)}
    return out


def mapping(mocap: Path, stride: int, max_takes: int | None) -> dict[str, object]:
    takes = sorted(list(mocap.rglob("*.bvh.gz")) + list(mocap.rglob("*.bvh")))[:max_takes]
    rows: dict[str, list[dict]] = {r: [] for r in ROBOTS}
    t_correct: list[float] = []
    failed = 0
    for path in takes:
        try:
            take = load_mocap(path, stride=stride)
        except Pose2RobotError:
            failed += 1
            continue
        for p in take.positions_m:
            try:
                t0 = time.perf_counter()
                twin = correct_twin(p)
                t_correct.append(time.perf_counter() - t0)
            except Pose2RobotError:
                failed += 1
                continue
            for robot in ROBOTS:
                prof = get_profile(robot)
                t0 = time.perf_counter()
                r = prof.map_twin(twin)
                dt = time.perf_counter() - t0
                rows[robot].append(
                    {
                        "t": dt,
                        "nan": not bool(np.isfinite(r.q_rad).all()),
                        "violations": len(prof.limit_violations(r.q_rad)),
                        "reachable": r.reachable,
                        "dir": r.direction_errors_deg(),
                        "type_ii": r.accuracy.mean_pct,
                    }
                )
    out: dict[str, object] = {
        "takes": len(takes),
        "failed": failed,
        "correct_twin_median_ms": 1e3 * float(np.median(t_correct)),
    }
    for robot, rs in rows.items():
        reach = np.array([r["reachable"] for r in rs])
        dirs = np.array([r["dir"] for r in rs])
        out[robot] = {
            "poses": len(rs),
            "limit_violations": int(sum(r["violations"] for r in rs)),
            "nan_poses": int(sum(r["nan"] for r in rs)),
            "reachable_share": float(reach.mean()),
            "median_dir_err_deg_reachable": float(np.median(dirs[reach])) if reach.any() else None,
            "median_dir_err_deg_all": float(np.median(dirs)),
            "type_ii_mean": float(np.mean([r["type_ii"] for r in rs])),
            "type_ii_mean_reachable": float(np.mean([r["type_ii"] for r, ok in zip(rs, reach, strict=True) if ok]))
            if reach.any()
            else None,
            "map_twin_median_ms": 1e3 * float(np.median([r["t"] for r in rs])),
            "map_twin_p90_ms": 1e3 * float(np.percentile([r["t"] for r in rs], 90)),
        }
    return out


def transport(n: int) -> dict[str, dict[str, float]]:
    out = {}
    for robot in ("inmoov", "nao"):
        prof = get_profile(robot)
        a, b = prof.home_rad, prof.home_rad + 0.02 * (prof.upper_rad - prof.home_rad)
        with RobotEmulator(prof, port=0) as sim, RobotLinkClient(prof, "127.0.0.1", sim.port) as client:
            rtts = []
            t0 = time.perf_counter()
            for i in range(n):
                rtts.append(client.send_targets(a if i % 2 else b).round_trip_s)
            elapsed = time.perf_counter() - t0
            t1 = time.perf_counter()
            for _ in range(n // 5):
                client.read_joints()
            t_get = (time.perf_counter() - t1) / (n // 5)
        out[robot] = {
            "commands": n,
            "round_trip_median_ms": 1e3 * float(np.median(rtts)),
            "round_trip_p99_ms": 1e3 * float(np.percentile(rtts, 99)),
            "sustained_rate_hz": n / elapsed,
            "read_joints_ms": 1e3 * t_get,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mocap", type=Path, required=True)
    ap.add_argument("--stride", type=int, default=20)
    ap.add_argument("--max-takes", type=int, default=None)
    ap.add_argument("--commands", type=int, default=2000)
    ap.add_argument("--out", type=Path, default=Path("runs/eval_robots"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {
        "fk": fk_errors(),
        "transport": transport(args.commands),
        "stride": args.stride,
        "mapping": mapping(args.mocap, args.stride, args.max_takes),
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
