"""Time YumiModel forward kinematics: median and p99 of single calls, in microseconds.

Usage::

    .venv/bin/python scripts/bench_yumi_fk.py [--calls 20000] [--batch 1000]

Each call gets a fresh random in-limit joint vector (seeded); the timer wraps the call only. Numbers
depend on the machine and its load: rerun them where they matter.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

import numpy as np

from pose2robot.twins.yumi.joints import LOWER_RAD, UPPER_RAD, arm_slice
from pose2robot.twins.yumi.model import YumiModel

log = logging.getLogger("bench_yumi_fk")


def time_calls_us(fn, inputs: np.ndarray, warmup: int = 200) -> np.ndarray:
    """Wall time of ``fn(x)`` for each ``x`` in ``inputs`` (µs), after ``warmup`` untimed calls."""
    for x in inputs[:warmup]:
        fn(x)
    out = np.empty(len(inputs))
    clock = time.perf_counter_ns
    for i, x in enumerate(inputs):
        t0 = clock()
        fn(x)
        out[i] = clock() - t0
    return out / 1e3


def _report(name: str, us: np.ndarray, per: int = 1) -> None:
    log.info(
        "%-34s median %8.2f µs   p99 %8.2f µs   (n=%d%s)",
        name,
        np.median(us),
        np.percentile(us, 99),
        len(us),
        f", {per} rows per call -> median {np.median(us) / per:.2f} µs/row" if per > 1 else "",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--batch", type=int, default=1000, help="rows per arm_frames_batch call")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    model = YumiModel.default()
    rng = np.random.default_rng(args.seed)
    q14 = rng.uniform(LOWER_RAD, UPPER_RAD, size=(args.calls, 14))
    q_left = np.ascontiguousarray(q14[:, arm_slice("left")])
    _report("arm_frames('left', q7)", time_calls_us(lambda q: model.arm_frames("left", q), q_left))
    _report(
        "arm_frames both arms",
        time_calls_us(lambda q: (model.arm_frames("left", q[:7]), model.arm_frames("right", q[7:])), q14),
    )
    _report("fk(q14) all links", time_calls_us(model.fk, q14[: max(args.calls // 10, 1)]))
    batches = rng.uniform(LOWER_RAD[:7], UPPER_RAD[:7], size=(50, args.batch, 7))
    _report(
        f"arm_frames_batch (N={args.batch})",
        time_calls_us(lambda Q: model.arm_frames_batch("left", Q), batches, warmup=5),
        per=args.batch,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
