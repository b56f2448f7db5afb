"""Vision sub-commands: ``estimate`` (image -> skeleton JSON), ``train``, ``train-lifter`` and ``evaluate``.

Input is validated before anything heavy is imported or loaded: ``estimate`` decodes the photo and checks
``--box`` against it before torch and the weights load."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from dataclasses import replace
from pathlib import Path

from pose2robot.cli.backend_arg import add_backend_argument
from pose2robot.vision.backend_names import BACKENDS, DEFAULT_BACKEND, DEPRECATED_BACKENDS, canonical_backend

log = logging.getLogger(__name__)

ESTIMATE_DESCRIPTION = """\
Find the person in a photo and estimate their 3D skeleton: 15 joints in the body frame, metres (pelvis at
the origin; docs/conventions.md). Prints the skeleton JSON that `pose2robot map --skeleton` reads. The
photo should show one person, most of the body in view; --box (the person's extent in pixels) helps when
several people or a cluttered scene are in view. The first run after installing takes a few seconds longer
(the network is compiled once and cached in ~/.cache/pose2robot).

exit codes:
  0  skeleton printed (or written to --out)
  2  bad input: not an image, unreadable, too large or too small, or --box outside the photo
  3  no person found in the photo (or in the --box)"""

TRAIN_DESCRIPTION = """\
Train the pose network (PoseNet) on LSPET (2D keypoints) and synthetic renders (3D joints); for
developers (docs/vision.md). Writes checkpoints and metrics.csv to --out; `scripts/train_export_weights.py`
turns a checkpoint into shippable weights.

exit codes: 0 trained, 2 bad option or data folder"""

TRAIN_LIFTER_DESCRIPTION = """\
Train the lifter, the small network that turns 2D keypoints into 3D joints, on motion-capture takes
(BVH) seen from random cameras; for developers (docs/vision.md). Writes lifter.pt and metrics.csv to --out.

exit codes: 0 trained, 2 bad option or data folder"""

EVALUATE_DESCRIPTION = """\
Measure the pose network on test data; for developers (docs/vision.md): PCK@0.2 on the LSPET validation
split (2D), MPJPE on held-out synthetic renders (3D, mm) and the latency per image. Writes summary.json,
per-joint tables and plots to --out and prints the summary.

exit codes: 0 evaluated, 2 bad option or data folder"""


def _estimate(args: argparse.Namespace) -> int:
    from pose2robot.vision.geometry import clip_box
    from pose2robot.vision.image_io import read_image

    started = time.perf_counter()
    rgb = read_image(args.image)  # bad files and boxes fail before the model loads
    h, w = rgb.shape[:2]
    if args.box is not None:
        clip_box(args.box, h, w)
    log.info("estimate: read %s (%dx%d) in %.3f s", args.image, w, h, time.perf_counter() - started)
    t = time.perf_counter()
    from pose2robot.vision.estimator import make_estimator

    log.info("estimate: imported the estimator (torch) in %.2f s", time.perf_counter() - t)
    t = time.perf_counter()
    with make_estimator(args.backend, weights=args.weights, threads=args.threads) as est:
        log.info("estimate: loaded the %s estimator in %.2f s", args.backend, time.perf_counter() - t)
        t = time.perf_counter()
        result = est.estimate(rgb, box=args.box)
        log.info("estimate: person score %.2f, inference %.3f s", result.person_score, time.perf_counter() - t)
    doc = result.to_json()
    text = json.dumps(doc, indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json or not args.out:
        print(text)
    else:
        print(f"person score {result.person_score:.2f}; skeleton written to {args.out}", file=sys.stderr)
    return 0


def _train(args: argparse.Namespace) -> int:
    if args.arch == "blazepose":
        from pose2robot.vision.training.blazepose.cli import train_from_args

        return train_from_args(args)
    if args.trainable:
        from pose2robot.errors import InvalidInput

        raise InvalidInput("train --trainable applies to --arch blazepose (PoseNet trains all its layers)")
    from pose2robot.vision.losses import LossWeights
    from pose2robot.vision.train import TrainConfig, role_settings, train

    model = _model_config(args)
    cfg = TrainConfig(
        lspet_dir=Path(args.lspet), out_dir=Path(args.out),
        synth_dir=Path(args.synth) if args.synth else None, cache_dir=Path(args.cache),
        epochs=args.epochs, batch_size=args.batch_size, lr=2e-3 if args.lr is None else args.lr, seed=args.seed,
        device=_device(args.device), threads=args.threads,
        checkpoint_minutes=args.checkpoint_minutes, resume=args.resume,
        init=Path(args.init) if args.init else None, **role_settings(args.role, model.input_size),
        synth_fraction=args.synth_fraction, losses=LossWeights(joints_3d=args.loss_3d_weight),
        model=model,
    )  # fmt: skip
    print(f"checkpoints and metrics.csv in {train(cfg).parent}", file=sys.stderr)
    return 0


def _model_config(args: argparse.Namespace):  # noqa: ANN202 - PoseNetConfig, imported lazily
    """PoseNetConfig of ``train``: the --init checkpoint's (or the default), with --expand / --blocks /
    --input-size applied (a larger one than --init's grows it, :mod:`pose2robot.vision.grow`)."""
    from pose2robot.errors import InvalidInput
    from pose2robot.vision.model import PoseNetConfig
    from pose2robot.vision.train import checkpoint_config

    last = Path(args.out) / "last.pt"
    resuming = args.resume and last.is_file()
    if resuming:
        base = checkpoint_config(last)
    else:
        base = checkpoint_config(Path(args.init)) if args.init else PoseNetConfig()
    given = {"expand": args.expand, "blocks": args.blocks, "input_size": args.input_size}
    fields = {k: v for k, v in given.items() if v is not None}
    try:
        config = replace(base, **fields)
    except ValueError as exc:
        raise InvalidInput(f"train: {exc}") from None
    if resuming and config != base:
        raise InvalidInput(f"train --resume continues {last} with its architecture ({base}); "
                           "drop --expand / --blocks / --input-size, or start a new --out with --init")  # fmt: skip
    return config


def person_box_arg(text: str) -> tuple[float, ...]:
    """argparse type of ``--box X0,Y0,X1,Y1`` (a usage error, exit 2, when malformed)."""
    from pose2robot.errors import InvalidInput
    from pose2robot.vision.geometry import parse_box

    try:
        return parse_box(text)
    except InvalidInput as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _blocks(text: str) -> tuple[int, ...]:
    try:
        blocks = tuple(int(b) for b in text.split(","))
    except ValueError:
        blocks = ()
    if len(blocks) != 4 or min(blocks) < 1:
        raise argparse.ArgumentTypeError(f"expected 4 positive block counts like 2,3,3,3, got {text!r}")
    return blocks


def _parts(text: str) -> tuple[str, ...]:
    parts = tuple(p.strip() for p in text.split(",") if p.strip())
    if not parts:
        raise argparse.ArgumentTypeError(f"expected comma-separated trunk part names like stage8,tail8, got {text!r}")
    return parts


def _train_lifter(args: argparse.Namespace) -> int:
    from pose2robot.errors import InvalidInput
    from pose2robot.vision.lifter import LifterConfig, LifterTrainConfig, NoiseConfig, train_lifter

    try:
        cfg = LifterTrainConfig(
            mocap_dir=Path(args.mocap), out_dir=Path(args.out), pairs=args.pairs, steps=args.steps,
            batch_size=args.batch_size, lr=args.lr, seed=args.seed, threads=args.threads,
            model=LifterConfig(width=args.width),
            noise=NoiseConfig(sigma_max=args.noise_sigma, p_outlier=args.noise_outliers,
                              outlier_max=args.noise_outlier_max, p_limb_swap=args.noise_limb_swap),
            detections=Path(args.detections) if args.detections else None,
            detected_fraction=args.detected_fraction, init=Path(args.init) if args.init else None,
        )  # fmt: skip
    except ValueError as exc:
        raise InvalidInput(f"train-lifter: {exc}") from None
    print(f"lifter weights in {train_lifter(cfg)}", file=sys.stderr)
    return 0


def _device(name: str) -> str:
    if name != "auto":
        return name
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


#: ``evaluate --backend`` names that measure several estimators side by side.
EVALUATE_BACKENDS = {"both": ("posenet", "mediapipe"), "all": ("blazepose", "posenet", "mediapipe")}


def _evaluate(args: argparse.Namespace) -> int:
    from pose2robot.errors import InvalidInput
    from pose2robot.vision.training.evaluate import EvalConfig, run_evaluation

    if args.weights and args.backend in EVALUATE_BACKENDS:
        raise InvalidInput(f"evaluate --weights names one backend's weights; --backend {args.backend} measures "
                           f"several ({', '.join(EVALUATE_BACKENDS[args.backend])}): choose one of them")  # fmt: skip
    cfg = EvalConfig(
        lspet_dir=Path(args.lspet) if args.lspet else None,
        synth_dir=Path(args.synth) if args.synth else None,
        out_dir=Path(args.out), backends=EVALUATE_BACKENDS.get(args.backend, (canonical_backend(args.backend),)),
        weights=Path(args.weights) if args.weights else None, limit=args.limit, threads=args.threads,
    )  # fmt: skip
    summary = run_evaluation(cfg)
    print(json.dumps(summary, indent=2))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("estimate", description=ESTIMATE_DESCRIPTION)
    p.add_argument("image", help="photo file (JPEG, PNG, BMP, TIFF or WebP; at most 40 megapixels)")
    p.add_argument("--json", action="store_true", help="print the skeleton JSON on stdout (default without --out)")
    p.add_argument("--out", help="also write the skeleton JSON to this file (feeds `pose2robot map --skeleton`)")
    add_backend_argument(p)
    p.add_argument("--weights", help="the backend's weights file (default: the shipped one in weights/)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--box", type=person_box_arg, metavar="X0,Y0,X1,Y1",
                   help="the person's extent in pixels when known (skips automatic person finding)")  # fmt: skip
    p.set_defaults(func=_estimate)

    t = subparsers.add_parser("train", description=TRAIN_DESCRIPTION)
    t.add_argument("--lspet", required=True, help="LSPET folder (annotations.json + images/)")
    t.add_argument("--synth", help="folder of synthetic shards (*.npz from scripts/make_synth.py)")
    t.add_argument("--out", required=True, help="run folder: last.pt, best.pt, metrics.csv")
    t.add_argument("--cache", default="runs/cache", help="pre-decoded image cache folder (default runs/cache)")
    t.add_argument("--epochs", type=int, default=60, help="passes over the training data (default 60)")
    t.add_argument("--batch-size", type=int, default=32, help="images per optimiser step (default 32)")
    t.add_argument("--arch", choices=("posenet", "blazepose"), default="posenet",
                   help="posenet: from scratch; blazepose: fine-tune the imported BlazePose (--init)")  # fmt: skip
    t.add_argument("--lr", type=float, help="peak learning rate (default 2e-3 posenet, 1e-4 blazepose)")
    t.add_argument("--synth-fraction", type=float, default=0.25, help="share of synthetic samples per batch")
    t.add_argument("--loss-3d-weight", type=float, default=4.0, help="weight of the 3D L1 loss (m)")
    t.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    t.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto", help="default: cuda if present")
    t.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1: leave a core free)")
    t.add_argument("--checkpoint-minutes", type=float, default=5.0, help="save last.pt this often (default 5)")
    t.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    t.add_argument("--init", help="warm start from this checkpoint's weights (new optimiser and schedule)")
    t.add_argument(
        "--role",
        choices=("both", "find", "refine"),
        default="both",
        help="which estimate pass the network is for (augmentation preset; default both)",
    )
    t.add_argument("--expand", type=int, help="inverted-residual expansion (default: --init's, else 3)")
    t.add_argument("--blocks", type=_blocks, help="blocks at stride 4,8,16,16 (default: --init's, else 2,3,3,3)")
    t.add_argument("--input-size", type=int, help="crop side in pixels, a multiple of 16 (default: --init's, else 128)")
    t.add_argument("--trainable", type=_parts, metavar="PART[,PART]",
                   help="blazepose: trunk parts to fine-tune besides the tail and heads (stem, block128, stage64, "
                        "stage32, stage16, stage8, tail8; default none: the trunk stays frozen)")  # fmt: skip
    t.set_defaults(func=_train)

    lt = subparsers.add_parser("train-lifter", description=TRAIN_LIFTER_DESCRIPTION)
    lt.add_argument("--mocap", required=True, help="folder of .bvh / .bvh.gz takes (searched recursively)")
    lt.add_argument("--out", required=True, help="run folder: lifter.pt, metrics.csv")
    lt.add_argument("--pairs", type=int, default=150_000, help="2D/3D pairs drawn (random bodies and cameras)")
    lt.add_argument("--steps", type=int, default=12_000, help="optimiser steps (default 12000)")
    lt.add_argument("--batch-size", type=int, default=256, help="pairs per optimiser step (default 256)")
    lt.add_argument("--width", type=int, default=384, help="hidden width of the MLP")
    lt.add_argument("--noise-sigma", type=float, default=0.08, help="max std of the 2D jitter (normalised)")
    lt.add_argument("--noise-outliers", type=float, default=0.05, help="per-joint probability of a 2D jump")
    lt.add_argument("--noise-outlier-max", type=float, default=0.6, help="largest 2D jump (normalised)")
    lt.add_argument("--noise-limb-swap", type=float, default=0.0, help="per-limb probability of a L/R swap")
    lt.add_argument("--lr", type=float, default=1e-3, help="peak learning rate (cosine decay)")
    lt.add_argument("--detections", help="the estimator's 2D on training renders (scripts/detect_renders.py)")
    lt.add_argument("--detected-fraction", type=float, default=0.5, help="share of each batch from --detections")
    lt.add_argument("--init", help="start from this lifter (lifter.pt or a weights file; its width is kept)")
    lt.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    lt.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    lt.set_defaults(func=_train_lifter)

    e = subparsers.add_parser("evaluate", description=EVALUATE_DESCRIPTION)
    e.add_argument("--lspet", help="LSPET folder; the fixed validation split is used")
    e.add_argument("--synth", help="folder of synthetic shards; held-out takes are used")
    e.add_argument(
        "--backend",
        choices=(*BACKENDS, "both", "all", *DEPRECATED_BACKENDS),
        default=DEFAULT_BACKEND,
        help="which estimator to measure: blazepose (default), posenet ('ours' is its deprecated name), "
        "mediapipe, both (posenet and mediapipe) or all three side by side",
    )
    e.add_argument("--weights", help="the weights file of a single measured backend (default: the shipped one)")
    e.add_argument("--limit", type=int, help="evaluate at most this many images per set")
    e.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    e.add_argument("--out", required=True, help="folder for summary.json, per-joint tables and plots")
    e.set_defaults(func=_evaluate)
