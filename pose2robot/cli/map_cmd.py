"""``pose2robot map``: skeleton JSON (or JSON lines) -> human twin + YuMi joint targets + accuracy."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from pose2robot.mapping.retarget import MappingConfig, MappingResult, map_skeleton
from pose2robot.robots import ROBOTS, RobotMapping, get_profile
from pose2robot.twins.human.skeleton import read_skeleton_file


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map",
        help="map a 15-joint skeleton to YuMi joint targets",
        description="Correct the human twin to a skeleton and map its arms onto the YuMi twin. FILE is JSON "
        '{"joints": {name: [x, y, z]}, "units": "m"} with the 15 joint names, or JSON lines '
        "with one such object per line (one answer per line). Exit 0 on success, 2 on bad input.",
    )
    p.add_argument("--skeleton", required=True, metavar="FILE", help="skeleton JSON or JSON-lines file")
    p.add_argument(
        "--mirror",
        action="store_true",
        help="operator faces the robot: the person's left arm drives the robot's right arm",
    )
    p.add_argument("--json", action="store_true", help="print JSON (one object per input skeleton)")
    p.add_argument(
        "--robot",
        choices=ROBOTS,
        default="yumi",
        help="robot profile to map onto (default yumi; docs/robots.md)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    robot = getattr(args, "robot", "yumi")
    if robot != "yumi":
        return _run_profile(args, robot)
    skeletons = list(read_skeleton_file(args.skeleton))  # validates the whole file before any output
    config = MappingConfig(mirror=args.mirror)
    results = [(where, map_skeleton(p, config)) for where, p in skeletons]
    for where, result in results:
        if args.json:
            print(json.dumps(result.to_json(), allow_nan=False))
        else:
            print(_table(where, result))
    sys.stdout.flush()
    return 0


def _table(where: str, r: MappingResult) -> str:
    acc = r.accuracy
    lines = [f"{where}:", "  YuMi joint targets (deg):"]
    for name, v in r.robot_joints().items():
        lines.append(f"    {name:16s} {np.degrees(v):9.3f}")
    lines.append(
        f"  accuracy type II: left {acc.left.accuracy_pct:.2f} %, right {acc.right.accuracy_pct:.2f} %, "
        f"mean {acc.mean_pct:.2f} %"
    )
    for side, a in (("left", acc.left), ("right", acc.right)):
        lines.append(
            f"    {side}: mean position error {a.mean_position_error_mm:.1f} mm, direction error "
            f"upper arm {a.upper_arm_direction_error_deg:.2f}°, forearm {a.forearm_direction_error_deg:.2f}°"
        )
    if r.saturated:
        lines.append(f"  at joint limits (pose not fully reachable): {', '.join(r.saturated)}")
    return "\n".join(lines)


def _run_profile(args: argparse.Namespace, robot: str) -> int:
    """``--robot inmoov|nao``: the same input and output shape through that robot's profile."""
    skeletons = list(read_skeleton_file(args.skeleton))
    profile = get_profile(robot)
    results = [(where, profile.map_skeleton(p, mirror=args.mirror)) for where, p in skeletons]
    for where, result in results:
        print(json.dumps(result.to_json(), allow_nan=False) if args.json else _profile_table(where, result))
    sys.stdout.flush()
    return 0


def _profile_table(where: str, r: RobotMapping) -> str:
    acc = r.accuracy
    lines = [f"{where}:", f"  {r.robot} joint targets (deg):"]
    for name, v in r.robot_joints().items():
        lines.append(f"    {name:24s} {np.degrees(v):9.3f}")
    lines.append(
        f"  accuracy type II: left {acc.left.accuracy_pct:.2f} %, right {acc.right.accuracy_pct:.2f} %, "
        f"mean {acc.mean_pct:.2f} %"
    )
    for side, a in (("left", acc.left), ("right", acc.right)):
        lines.append(
            f"    {side}: direction error upper arm {a.upper_arm_direction_error_deg:.2f}°, "
            f"forearm {a.forearm_direction_error_deg:.2f}°"
        )
    if r.saturated:
        lines.append(f"  at joint limits (pose not fully reachable): {', '.join(r.saturated)}")
    return "\n".join(lines)
