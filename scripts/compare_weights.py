"""Compare PoseNet weights files (and refine crop scales) on LSPET photos, interleaved in one run.

    .venv/bin/python scripts/compare_weights.py --lspet ../shared/data/lspet \
        --weights weights/posenet.pt runs/cand/new.pt --crop-scale 1.6 1.7 1.8 [--train-every 9] [--repeat 3]

For every (weights, crop scale) pair: full estimate path PCK@0.2 (``pose2robot.vision.training.evaluate.pck02_lsp``:
LSP convention, 14 labelled joints, visible only; a photo where no person is found misses every joint) on
the validation split, and with ``--train-every K`` also on every K-th training photo (a second opinion when
choosing a setting, so the choice is not tuned to the validation split alone). Latency: the estimators run
image by image in turn, ``--repeat`` times, so a machine whose speed drifts during the run (this shared one
does, ~1.5x) affects all of them alike; medians and the ratio to the first are printed. Writes JSON to stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import ExitStack
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pose2robot.vision.backend import Estimator
from pose2robot.vision.estimator import PoseEstimator
from pose2robot.vision.image_io import read_image
from pose2robot.vision.training.evaluate import estimate_keypoints, pck02_lsp
from pose2robot.vision.training.lspet import load_lspet, split_indices


def _latency(estimators: dict[str, Estimator], images: list[np.ndarray], repeat: int) -> dict[str, float]:
    """Median ``estimate()`` time (ms) per estimator, each image run by every estimator in turn."""
    times: dict[str, list[float]] = {name: [] for name in estimators}
    for _ in range(repeat):
        for rgb in images:
            for name, est in estimators.items():
                times[name] += list(estimate_keypoints(est, [rgb]).estimate_s)
    return {name: 1000.0 * float(np.median(t)) for name, t in times.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lspet", type=Path, required=True, help="LSPET folder (its fixed validation split)")
    parser.add_argument("--weights", type=Path, nargs="+", required=True)
    parser.add_argument("--crop-scale", type=float, nargs="*", default=[], help="default: each file's own")
    parser.add_argument("--train-every", type=int, default=0, help="also every K-th training photo (0: no)")
    parser.add_argument("--latency-images", type=int, default=200, help="validation photos for latency")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)

    data = load_lspet(args.lspet)
    train, val = split_indices(len(data))
    sets = {"val": val}
    if args.train_every > 0:
        sets["train"] = train[:: args.train_every]
    photos = {name: [read_image(data.files[i]) for i in idx] for name, idx in sets.items()}
    with ExitStack() as stack:
        estimators: dict[str, Estimator] = {
            f"{w}@{s if s else 'own'}": stack.enter_context(PoseEstimator(w, threads=args.threads, crop_scale=s))
            for w in args.weights
            for s in (args.crop_scale or [None])
        }
        result: dict[str, dict[str, float]] = {name: {} for name in estimators}
        for name, est in tqdm(estimators.items(), desc="PCK", unit="setting"):
            for set_name, idx in sets.items():
                run = estimate_keypoints(est, photos[set_name])
                result[name][f"pck02_{set_name}"] = pck02_lsp(
                    run.keypoints_px, data.keypoints_px[idx], data.visible[idx]
                )
        latency = _latency(estimators, photos["val"][: args.latency_images], args.repeat)
    first = next(iter(latency.values()))
    for name, ms in latency.items():
        result[name]["latency_ms_median"] = ms
        result[name]["latency_ratio_to_first"] = ms / first
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
