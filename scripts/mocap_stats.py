"""Load every BVH take under a mocap folder and summarise it per source (sub-folder).

    .venv/bin/python scripts/mocap_stats.py --mocap ../shared/data/mocap

Prints, per source: takes parsed / failed, frames, fps, median segment lengths (m) over all frames, and the
mean load+convert time per take. Failures are listed with their error message.

Handedness check: for forward-travelling takes (``--forward-takes`` regex; default the Bandai walk / run /
dash takes and CMU 02_01, 02_02, both walks) that travel more than 1 m, the share of frames whose left hip
lies on the left of the travel direction, ``(p_lhip - p_rhip) · (z x travel) > 0``.
"""

from __future__ import annotations

import argparse
import logging
import re
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pose2robot.errors import Pose2RobotError
from pose2robot.sequences.mocap import MocapSkeletons, load_mocap
from pose2robot.twins.human.joints import HumanJoint as J

log = logging.getLogger("mocap_stats")


def find_takes(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.name.endswith((".bvh", ".bvh.gz")))


def left_on_left(take: MocapSkeletons) -> float | None:
    """Share of frames with the left hip left of the travel direction; None if it travels < 1 m."""
    p = take.positions_m
    travel = p[-1, J.PELVIS] - p[0, J.PELVIS]
    travel[2] = 0.0
    if np.linalg.norm(travel) < 1.0:
        return None
    left = np.cross([0.0, 0.0, 1.0], travel / np.linalg.norm(travel))
    return float(np.mean((p[:, J.LEFT_HIP] - p[:, J.RIGHT_HIP]) @ left > 0))


def summarise(
    source: str, takes: list[MocapSkeletons], seconds: list[float], failures: list[str], forward: re.Pattern
) -> str:
    lines = [
        f"== {source}: {len(takes)} takes parsed, {len(failures)} failed, "
        f"{sum(len(t) for t in takes)} frames, fps {sorted({round(t.fps, 2) for t in takes})}, "
        f"{np.mean(seconds) * 1e3:.0f} ms/take (max {np.max(seconds) * 1e3:.0f})"
    ]
    if takes:
        keys = takes[0].segment_lengths_m().keys()
        per_key = {k: np.concatenate([t.segment_lengths_m()[k] for t in takes]) for k in keys}
        lines += [
            f"   {k:28s} median {np.median(v):.3f} m  (p5 {np.percentile(v, 5):.3f}, p95 {np.percentile(v, 95):.3f})"
            for k, v in per_key.items()
        ]
        heights = np.concatenate([t.positions_m[:, 2, 2] - t.positions_m[:, :, 2].min(axis=1) for t in takes])
        lines.append(f"   head top above lowest joint: median {np.median(heights):.3f} m")
        shares = [x for t in takes if forward.search(t.take) and (x := left_on_left(t)) is not None]
        if shares:
            lines.append(
                f"   handedness: {len(shares)} forward-travelling takes, left hip on the left in "
                f"{np.mean(shares):.1%} of their frames (worst take {min(shares):.1%})"
            )
    lines += [f"   FAILED {f}" for f in failures]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mocap", type=Path, required=True, help="folder with one sub-folder per source")
    parser.add_argument(
        "--forward-takes",
        default=r"_(walk|run|dash)_|^002_0[12]$",
        help="regex of take names that travel forward (handedness check)",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    paths = find_takes(args.mocap)
    if not paths:
        parser.error(f"no .bvh / .bvh.gz files under {args.mocap}")
    takes, seconds, failures = defaultdict(list), defaultdict(list), defaultdict(list)
    for path in tqdm(paths, desc="takes", unit="take"):
        source = path.parent.relative_to(args.mocap).as_posix()
        t0 = time.perf_counter()
        try:
            takes[source].append(load_mocap(path, source=source))
        except Pose2RobotError as exc:
            failures[source].append(f"{path.name}: {exc}")
        seconds[source].append(time.perf_counter() - t0)
    for source in sorted(seconds):
        print(summarise(source, takes[source], seconds[source], failures[source], re.compile(args.forward_takes)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
