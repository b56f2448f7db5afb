"""Latency of the BlazePose network variants (forward of one crop, uint8 in, numpy out), interleaved.

    python scripts/bench_blazepose.py WEIGHTS [--repeats 40] [--threads 1 2] [--sizes 256 192 160] [--onnx]

Variants: torch eager, traced + frozen, traced + frozen channels-last, per input size; ``--onnx``: the
module exported to ONNX and run by onnxruntime (needs ``onnxruntime``). Rounds interleave the variants
so that machine load hits them alike; prints the median per variant (ms).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.vision.blazepose.heads import BlazePoseSkeleton  # noqa: E402
from pose2robot.vision.blazepose.runtime import SkeletonRunner  # noqa: E402
from pose2robot.vision.blazepose.weights import load_skeleton  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("weights", type=Path)
    p.add_argument("--repeats", type=int, default=40)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--sizes", type=int, nargs="+", default=[256, 192, 160])
    p.add_argument("--onnx", action="store_true")
    p.add_argument("--eager", action="store_true", help="also torch eager (slow)")
    args = p.parse_args(argv)
    rng = np.random.default_rng(0)
    times: dict[str, list[float]] = {}
    for threads in args.threads:
        variants: dict[str, Callable[[np.ndarray], object]] = {}
        crops = {s: rng.integers(0, 255, (1, s, s, 3), dtype=np.uint8) for s in args.sizes}
        for s in args.sizes:  # a fresh model each: channels-last conversion is in place

            def fresh() -> BlazePoseSkeleton:
                return load_skeleton(args.weights)[0]

            if args.eager:
                eager = SkeletonRunner(fresh(), s, threads, channels_last=False, freeze=False)
                variants[f"eager {s} t{threads}"] = eager.run
            variants[f"frozen {s} t{threads}"] = SkeletonRunner(fresh(), s, threads, channels_last=False).run
            variants[f"frozen channels-last {s} t{threads}"] = SkeletonRunner(fresh(), s, threads).run
            if args.onnx:
                variants[f"onnxruntime {s} t{threads}"] = SkeletonRunner(fresh(), s, threads, "onnxruntime").run
        torch.set_num_threads(threads)
        for _ in range(args.repeats):
            for name, fn in variants.items():
                crop = crops[int(name.split()[-2])]
                t0 = time.perf_counter()
                fn(crop)
                times.setdefault(name, []).append(time.perf_counter() - t0)
    for name, ts in times.items():
        print(f"{name:40s} median {1000 * np.median(ts):6.1f} ms  p90 {1000 * np.percentile(ts, 90):6.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
