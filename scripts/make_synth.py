"""Write shards of synthetic training images (npz) for the vision stage.

    .venv/bin/python scripts/make_synth.py --mocap ../shared/data/mocap --lspet ../shared/data/lspet \
        --out /tmp/synth --n 10000 --size 128 --seed 0 [--split train|val] [--shard-size 1000]

Each shard ``synth_<split>_<seed>_<k>.npz`` holds images (N, H, W, 3) uint8 RGB, kp2d (N, 15, 2) px,
kp3d_cam / kp3d_body (N, 15, 3) m, vis (N, 15) uint8 (0 outside, 1 hidden, 2 visible), bbox (N, 4) px,
K (N, 3, 3), meta (N,) JSON strings, and config (the SynthConfig as JSON). Sample ``i`` of the whole run is
drawn from seed ``[seed, i]``, so shards are reproducible. Prints images/second at the end.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pose2robot.errors import Pose2RobotError
from pose2robot.vision.synth.appearance import BackgroundBank
from pose2robot.vision.synth.generate import SynthConfig, SynthGenerator, config_json, stack
from pose2robot.vision.synth.poses import MocapPool

log = logging.getLogger("make_synth")


def write_shards(gen: SynthGenerator, n: int, out: Path, shard_size: int, prefix: str) -> list[Path]:
    """Generate samples 0..n-1 of ``gen`` into shards of ``shard_size``; returns the written paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    with tqdm(total=n, unit="img", desc="synth") as bar:
        for k, start in enumerate(range(0, n, shard_size)):
            samples = []
            for i in range(start, min(start + shard_size, n)):
                samples.append(gen.sample_at(i))
                bar.update(1)
            path = out / f"{prefix}_{k:04d}.npz"
            np.savez(path, **stack(samples), config=np.array(config_json(gen.cfg)))
            paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mocap", type=Path, help="mocap folder (.bvh/.bvh.gz); omitted: sampled poses only")
    parser.add_argument("--lspet", type=Path, help="LSPET folder for real backgrounds; omitted: procedural")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split", choices=("train", "val"), default="train")
    parser.add_argument("--shard-size", type=int, default=1000)
    parser.add_argument("--p-sampled-pose", type=float, default=0.25, help="share of range-of-motion poses")
    parser.add_argument("--p-real-background", type=float, default=0.5, help="share of LSPET backgrounds")
    parser.add_argument("--body", choices=("twin", "capsules"), default="twin")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    if args.n < 1 or args.shard_size < 1:
        parser.error("--n and --shard-size must be positive")
    try:
        cfg = SynthConfig(
            size=args.size,
            p_sampled_pose=args.p_sampled_pose if args.mocap else 1.0,
            p_real_background=args.p_real_background,
            body=args.body,
        )
        pool = MocapPool.load(args.mocap, args.split) if args.mocap else None
        bank = BackgroundBank.from_lspet(args.lspet, args.split, args.size, seed=args.seed) if args.lspet else None
    except Pose2RobotError as exc:
        parser.error(str(exc))
    if pool is not None:
        log.info("mocap %s: %d frames from %d takes", args.split, len(pool), len(pool.takes))
    gen = SynthGenerator(cfg, pool, bank, seed=args.seed)
    t0 = time.perf_counter()
    paths = write_shards(gen, args.n, args.out, args.shard_size, f"synth_{args.split}_{args.seed}")
    dt = time.perf_counter() - t0
    log.info(
        "wrote %d images in %d shards to %s: %.1f images/s (%.1f ms/image)",
        args.n,
        len(paths),
        args.out,
        args.n / dt,
        1e3 * dt / args.n,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
