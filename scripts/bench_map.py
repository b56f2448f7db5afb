"""Time ``map_skeleton`` per skeleton in-process, with a breakdown: correction / arm solving / accuracy.

    python scripts/bench_map.py [--skeletons tests/data/mocap_skeletons_cmu.jsonl] [--repeat 5] [--mirror]

Each skeleton is timed ``--repeat`` times and its median kept; the report gives the median and p99 of
those per-skeleton times in ms, for all skeletons and split into poses YuMi reaches (closed form only)
and poses it cannot reach (clipped + refined). Breakdown per skeleton: correction = ``correct_twin``;
accuracy = ``accuracy`` on the result's arms; arm solving = ``map_twin`` minus accuracy (chest frame,
closed-form solve, candidate choice, refinement, limit check). The 1-minute load average is printed beside
the figures: on a shared machine they scale with it.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import time
from pathlib import Path

import numpy as np

from pose2robot.mapping.accuracy import accuracy
from pose2robot.mapping.retarget import MappingConfig, map_skeleton, map_twin
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.skeleton import mirror_skeleton, read_skeleton_file

log = logging.getLogger("bench_map")
DEFAULT_SKELETONS = Path(__file__).resolve().parents[1] / "tests" / "data" / "mocap_skeletons_cmu.jsonl"


def _median_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def time_one(p: np.ndarray, config: MappingConfig, repeat: int) -> dict[str, float | bool]:
    """Per-stage median times (ms) of one skeleton."""
    result = map_skeleton(p, config)  # warm-up, and the arms for the accuracy timing
    target = mirror_skeleton(p) if config.mirror else p
    pose = correct_twin(target)
    acc_ms = _median_ms(
        lambda: accuracy(result.human_arms_chest, result.robot_arms_body, config.d, config.arm_length_cm), repeat
    )
    map_twin_ms = _median_ms(lambda: map_twin(pose, config), repeat)
    return {
        "total": _median_ms(lambda: map_skeleton(p, config), repeat),
        "correction": _median_ms(lambda: correct_twin(target), repeat),
        "arm_solving": max(map_twin_ms - acc_ms, 0.0),
        "accuracy": acc_ms,
        "reachable": not result.saturated,
    }


def _stats(x: list[float]) -> dict[str, float]:
    if not x:
        return {}
    return {"median_ms": round(float(np.median(x)), 4), "p99_ms": round(float(np.percentile(x, 99)), 4), "n": len(x)}


def summarise(rows: list[dict]) -> dict:
    out: dict = {"load_avg_1min": round(os.getloadavg()[0], 2), "cpus": os.cpu_count()}
    for label, keep in (
        ("all", lambda r: True),
        ("reachable", lambda r: r["reachable"]),
        ("unreachable", lambda r: not r["reachable"]),
    ):
        sel = [r for r in rows if keep(r)]
        out[label] = {
            stage: _stats([r[stage] for r in sel]) for stage in ("total", "correction", "arm_solving", "accuracy")
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skeletons", type=Path, default=DEFAULT_SKELETONS, help="skeleton JSON / JSON-lines file")
    ap.add_argument("--repeat", type=int, default=5, help="timings per skeleton (median kept)")
    ap.add_argument("--mirror", action="store_true")
    args = ap.parse_args()
    skeletons = [p for _, p in read_skeleton_file(args.skeletons)]
    config = MappingConfig(mirror=args.mirror)
    log.info(
        "%d skeletons from %s, %d repeats, load %.2f", len(skeletons), args.skeletons, args.repeat, os.getloadavg()[0]
    )
    rows = [time_one(p, config, args.repeat) for p in skeletons]
    print(json.dumps(summarise(rows), indent=1))


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    main()
