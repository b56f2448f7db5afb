"""Evaluate the BlazePose-based estimator on the LSPET validation split with the project's own evaluation
(``pose2robot.vision.training.evaluate``: full path PCK@0.2, labelled-box PCK, person found, per-joint, latency).

    python scripts/eval_blazepose.py WEIGHTS --lspet ../shared/data/lspet --out runs/h4/zero_shot.json \
        [--limit 200] [--passes 1|2] [--engine torch|onnxruntime] [--threads 1]
    python scripts/eval_blazepose.py WEIGHTS --lspet ... --latency 100    # estimate() medians, interleaved

WEIGHTS: the converted import (zero-shot) or a fine-tuned checkpoint / shipped file. ``--latency N``
instead times ``estimate()`` (decoded image in) on the first N validation photos for torch channels-last,
torch NCHW and onnxruntime, 1 and 2 threads (``--latency-threads``), 1 and 2 passes, interleaved per image.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pose2robot.errors import NoPersonDetected  # noqa: E402
from pose2robot.vision.blazepose.estimator import BlazePoseEstimator  # noqa: E402
from pose2robot.vision.image_io import read_image  # noqa: E402
from pose2robot.vision.training.evaluate import (
    _lspet_eval,  # noqa: E402
    print_report,
)
from pose2robot.vision.training.lspet import load_lspet, split_indices  # noqa: E402


def latency(weights: Path, lspet: Path, n: int, thread_counts: tuple[int, ...] = (1, 2)) -> dict[str, float]:
    data = load_lspet(lspet)
    _, val = split_indices(len(data))
    images = [read_image(data.files[i]) for i in val[:n]]
    variants = {}
    for threads in thread_counts:
        for engine, cl in (("torch", True), ("torch", False), ("onnxruntime", False)):
            for passes in (1, 2):
                name = f"{engine}{' channels-last' if cl else ''} t{threads} passes {passes}"
                variants[name] = (threads, BlazePoseEstimator(weights, threads=threads, engine=engine,
                                                              channels_last=cl, passes=passes))  # fmt: skip
    times: dict[str, list[float]] = {k: [] for k in variants}
    import torch

    for rgb in images:
        for name, (threads, est) in variants.items():
            torch.set_num_threads(threads)
            t0 = time.perf_counter()
            try:
                est.estimate(rgb)
            except NoPersonDetected:
                pass
            times[name].append(time.perf_counter() - t0)
    return {k: 1000.0 * float(np.median(v)) for k, v in times.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("weights", type=Path)
    p.add_argument("--lspet", type=Path, required=True)
    p.add_argument("--out", type=Path)
    p.add_argument("--limit", type=int)
    p.add_argument("--passes", type=int, default=1)
    p.add_argument("--engine", default="torch")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--latency", type=int, help="time estimate() variants on this many photos instead")
    p.add_argument("--latency-threads", type=int, nargs="+", default=[1, 2], help="thread counts to time")
    args = p.parse_args(argv)
    if args.latency:
        result: dict = {
            "estimate_ms_median": latency(args.weights, args.lspet, args.latency, tuple(args.latency_threads)),
            "images": args.latency,
        }
    else:
        with BlazePoseEstimator(args.weights, threads=args.threads, passes=args.passes, engine=args.engine) as est:
            result = _lspet_eval(est, args.lspet, args.limit)
        result.update(weights=str(args.weights), passes=args.passes, engine=args.engine, threads=args.threads)
    print_report(result, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
