"""Latency of the estimate path (decoded image in, skeleton out; both PoseNet passes) per backend.

    .venv/bin/python scripts/bench_vision.py [IMAGES...] [--backend blazepose posenet] [--threads 1] [--repeat 5]

Without IMAGES it uses the committed test images (tests/data/vision/person_*.png). Prints the median and
90th percentile per backend, all measured in this one run (``pose2robot.vision.training.evaluate.estimate_keypoints``
times each call; a miss counts like a hit).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from pose2robot.vision.backend_names import BACKENDS, DEFAULT_BACKEND
from pose2robot.vision.estimator import make_estimator
from pose2robot.vision.image_io import read_image
from pose2robot.vision.training.evaluate import estimate_keypoints

TEST_IMAGES = Path(__file__).resolve().parents[1] / "tests" / "data" / "vision"


def bench(backend: str, images: list[np.ndarray], repeat: int, threads: int) -> dict[str, float]:
    with make_estimator(backend, threads=threads) as est:
        estimate_keypoints(est, images[:3])  # warm up
        t = 1000.0 * estimate_keypoints(est, images * repeat).estimate_s
    return {"n": len(t), "median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("images", nargs="*", type=Path)
    parser.add_argument("--backend", nargs="+", default=[DEFAULT_BACKEND], choices=(*BACKENDS, "ours"))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    paths = args.images or sorted(TEST_IMAGES.glob("person_*.png"))
    images = [read_image(p) for p in paths]
    result = {b: bench(b, images, args.repeat, args.threads) for b in args.backend}
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
