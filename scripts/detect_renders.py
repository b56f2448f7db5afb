"""The estimator's 2D keypoints on synthetic renders, paired with their exact 3D: training data for the lifter.

    .venv/bin/python scripts/detect_renders.py --synth runs/synth --out runs/detections_train.npz \
        [--split train] [--weights weights/posenet.pt] [--limit 20000]
    pose2robot train-lifter --mocap ../shared/data/mocap --out runs/lifter_v3 \
        --init weights/posenet.pt --detections runs/detections_train.npz --lr 3e-4 --steps 4000 ...

Runs the whole estimate path (both passes) on every render of the ``synth_<split>_*.npz`` shards (only
``train`` renders for training: the held-out ``val`` renders are what ``pose2robot evaluate`` scores) and
writes ``kp2d_normalised`` (n, 15, 2) and ``kp3d`` (n, 15, 3) (see ``pose2robot.vision.lifter``). Renders
where the estimator finds nobody are skipped. Redo it after changing the PoseNet weights: the point is the
errors of *those* networks.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from pose2robot.vision.estimator import PoseEstimator
from pose2robot.vision.lifter import detection_pairs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--synth", type=Path, required=True, help="folder of synth_<split>_*.npz shards")
    parser.add_argument("--out", type=Path, required=True, help=".npz to write")
    parser.add_argument("--split", default="train", choices=("train", "val"))
    parser.add_argument("--weights", type=Path, help="PoseNet weights (default: shipped)")
    parser.add_argument("--limit", type=int, help="at most this many renders")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    shards = sorted(args.synth.glob(f"synth_{args.split}_*.npz"))
    if not shards:
        parser.error(f"no synth_{args.split}_*.npz in {args.synth} (make them with scripts/make_synth.py)")
    with PoseEstimator(args.weights, threads=args.threads) as est:
        pairs = detection_pairs(est, shards, args.limit)
    np.savez(args.out, **pairs, weights=str(est.weights), split=args.split)
    print(f"wrote {args.out}: {len(pairs['kp2d_normalised'])} detections from {len(shards)} shards")
    return 0


if __name__ == "__main__":
    sys.exit(main())
