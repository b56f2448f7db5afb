"""``pose2robot report``: accuracy report of one image or skeleton, or a batch table over a folder."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pose2robot.cli.backend_arg import add_backend_argument
from pose2robot.errors import InvalidInput
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.robots import ROBOTS

log = logging.getLogger(__name__)


def add_input_arguments(p: argparse.ArgumentParser) -> None:
    """IMAGE | --skeleton FILE, --mirror and the estimator options (shared with ``view``)."""
    p.add_argument("image", nargs="?", metavar="IMAGE", help="photo of one person (JPEG, PNG, ...)")
    p.add_argument("--skeleton", metavar="FILE", help="skeleton JSON instead of an image")
    p.add_argument(
        "--mirror",
        action="store_true",
        help="operator faces the robot: the person's left arm drives the robot's right arm",
    )
    p.add_argument("--robot", choices=ROBOTS, default="yumi", help="robot profile (default yumi; docs/robots.md)")
    add_backend_argument(p, extra_help=" (images)")
    p.add_argument("--weights", help="the backend's weights file (default: the shipped one in weights/)")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")


def load_transfers(args: argparse.Namespace, config: MappingConfig) -> list[tuple[Any, np.ndarray | None, dict]]:
    """[(transfer, rgb or None, source facts)] of IMAGE (one) or --skeleton FILE (one per skeleton)."""
    from pose2robot.pipeline import Pipeline
    from pose2robot.twins.human.skeleton import read_skeleton_file

    if (args.image is None) == (args.skeleton is None):
        raise InvalidInput("give exactly one input: an IMAGE or --skeleton FILE")
    if args.skeleton is not None:
        pipeline = Pipeline(None, config, robot=args.robot)
        return [
            (pipeline.from_skeleton(p), None, {"skeleton": where}) for where, p in read_skeleton_file(args.skeleton)
        ]
    from pose2robot.vision.estimator import make_estimator
    from pose2robot.vision.image_io import read_image

    rgb = read_image(args.image)  # bad files fail before the estimator loads
    with make_estimator(args.backend, weights=args.weights, threads=args.threads) as est:
        transfer = Pipeline(est, config, robot=args.robot).from_image(rgb)
    return [(transfer, rgb, {"image": str(args.image), "backend": args.backend})]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        description="Map an image (or skeleton) to the YuMi twin and write report.json, report.html and "
        "figures to --out. With --ground-truth (a skeleton JSON of the same pose) also accuracy "
        "type I and joint errors. --batch FOLDER reports every image of a folder (ground truth: "
        "a JSON with the same stem) as one table with means. Exit 0 ok, 2 bad input, 3 no person "
        "(single image). See docs/reports.md.",
    )
    add_input_arguments(p)
    p.add_argument("--ground-truth", metavar="SKELETON.json", help="ground-truth skeleton of the same pose")
    p.add_argument("--batch", metavar="FOLDER", help="report every image in FOLDER (instead of IMAGE)")
    p.add_argument("--per-image", action="store_true", help="with --batch: also a full report per image")
    p.add_argument("--no-scene", action="store_true", help="do not write the interactive scene.html")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config = MappingConfig(mirror=args.mirror)
    if args.batch is not None:
        return _batch(args, config)
    from pose2robot.reports.batch import read_ground_truth
    from pose2robot.reports.single import build_report, write_report

    gt = read_ground_truth(Path(args.ground_truth)) if args.ground_truth else None
    loaded = load_transfers(args, config)
    if len(loaded) != 1:
        raise InvalidInput(
            f"{args.skeleton} holds {len(loaded)} skeletons; a report takes one (use --batch FOLDER for many images)"
        )
    transfer, rgb, source = loaded[0]
    source["ground_truth"] = args.ground_truth
    report = build_report(transfer, config, gt, rgb, source, scene_html=not args.no_scene)
    write_report(report, args.out)
    acc = report.json["accuracy"]
    robot = "" if args.robot == "yumi" else f"{report.json['robot']['label']}: "
    line = f"{robot}type II {acc['type_ii']['mean']:.2f} %"
    if acc["type_i"] is not None:
        errs = report.json["errors_vs_ground_truth"]
        line = f"type I {acc['type_i']['mean']:.2f} %, " + line
        if errs["skeleton"] is not None:
            line += f", MPJPE {errs['skeleton']['mpjpe_twin_mm']:.1f} mm (estimate)"
        line += f", {errs['twin']['mpjpe_twin_mm']:.1f} mm (twin)"
    print(f"{line}; report in {Path(args.out) / 'report.html'}")
    sys.stdout.flush()
    return 0


def _batch(args: argparse.Namespace, config: MappingConfig) -> int:
    from pose2robot.pipeline import Pipeline
    from pose2robot.reports.batch import list_images, run_batch
    from pose2robot.vision.estimator import make_estimator

    if args.image is not None or args.skeleton is not None or args.ground_truth is not None:
        raise InvalidInput(
            "--batch FOLDER takes no IMAGE, --skeleton or --ground-truth (ground truths are FOLDER/<image stem>.json)"
        )
    list_images(args.batch)  # fail on a bad folder before the estimator loads
    with make_estimator(args.backend, weights=args.weights, threads=args.threads) as est:
        doc = run_batch(
            args.batch,
            args.out,
            Pipeline(est, config, robot=args.robot),
            config,
            progress=True,
            per_image=args.per_image,
        )
    s = doc["summary"]
    m = s["means"]
    parts = [
        f"{s['ok']} of {s['images']} images transferred ({s['no_person']} without a person, {s['invalid']} unreadable)"
    ]
    if m["type_i"]["mean"] is not None:
        parts.append(f"mean type I {m['type_i']['mean']:.2f} %")
    if m["type_ii"]["mean"] is not None:
        parts.append(f"mean type II {m['type_ii']['mean']:.2f} %")
    print("; ".join(parts) + f"; table in {Path(args.out) / 'batch.html'}")
    return 0
