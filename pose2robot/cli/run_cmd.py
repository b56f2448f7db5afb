"""``pose2robot run IMAGE``: image -> skeleton -> human twin -> YuMi twin -> PLC, end to end."""

from __future__ import annotations

import argparse
import json
import logging

import numpy as np

from pose2robot.cli.backend_arg import add_backend_argument
from pose2robot.cli.plc_cmds import parse_host_port
from pose2robot.cli.vision_cmds import person_box_arg
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.pipeline import Pipeline, Transfer, deliver, refuse_uncertain
from pose2robot.plc.client import PlcClient
from pose2robot.plc.registers import PlcState, RegisterMap
from pose2robot.robots import ROBOTS, get_profile
from pose2robot.vision.image_io import read_image


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        description="Estimate the person's skeleton, correct the human twin, map it to the YuMi twin and "
        "deliver the targets to the PLC, waiting for its acknowledgement. Exit codes: 0 delivered, "
        "2 bad input, 3 no person, 4 PLC unreachable / not acknowledged / fault, 5 the pose is uncertain and was "
        "not sent (the verdict's reasons are on stderr; look at the pose, then --confirm-uncertain sends it).",
    )
    p.add_argument("image", help="RGB photo (JPEG, PNG, ...)")
    p.add_argument("--robot", choices=ROBOTS, default="yumi", help="robot profile (default yumi; docs/robots.md)")
    p.add_argument(
        "--plc",
        "--robot-address",
        dest="plc",
        default=None,
        metavar="HOST:PORT",
        help="the robot's controller: YuMi's PLC, InMoov's / NAO's robot PC (default 127.0.0.1 and the "
        "robot's port, where `pose2robot plc-sim` / `robot-sim` listen: yumi 5020, inmoov 5800, nao 5810; "
        "a real PLC usually listens on 502)",
    )
    p.add_argument("--unit-id", type=int, default=1, help="Modbus unit id (default 1)")
    p.add_argument("--mirror", action="store_true", help="operator faces the robot (left arm drives right arm)")
    p.add_argument("--wait", action="store_true", help="wait until the robot reports it is at the target")
    p.add_argument("--dry-run", action="store_true", help="compute the targets but do not contact the PLC")
    p.add_argument(
        "--confirm-uncertain",
        action="store_true",
        help="send the pose even when its verdict is uncertain (low confidence, implausible skeleton, robot "
        "cannot reach it, ...; docs/vision.md, Verdict); without it an uncertain pose is not sent (exit 5)",
    )
    add_backend_argument(p)
    p.add_argument("--weights", default=None, help="the backend's weights file (default: the shipped one in weights/)")
    p.add_argument(
        "--box",
        type=person_box_arg,
        metavar="X0,Y0,X1,Y1",
        help="the person's extent in pixels when known (skips automatic person finding)",
    )
    p.add_argument("--connect-timeout", type=float, default=2.0, help="seconds to keep trying to connect")
    p.add_argument("--json", action="store_true", help="print the whole transfer as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pose2robot.vision.estimator import make_estimator  # torch is imported only for this command

    profile = get_profile(args.robot)
    host, port = parse_host_port(args.plc or f"127.0.0.1:{profile.default_port}")
    rgb = read_image(args.image)
    with make_estimator(args.backend, weights=args.weights) as estimator:
        pipeline = Pipeline(estimator, MappingConfig(mirror=args.mirror), robot=args.robot)
        transfer = pipeline.from_image(rgb, box=args.box)
    if not args.dry_run and not transfer.verdict.ok and not args.confirm_uncertain:
        _print(transfer, args.json)  # what was computed, with its verdict; then refused before any connection
        refuse_uncertain(transfer, False, "check the pose, then run again with --confirm-uncertain")
    if not args.dry_run and args.robot == "yumi":
        if not args.verbose:
            logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
        with PlcClient(
            host, port, register_map=RegisterMap(unit_id=args.unit_id), reconnect_timeout_s=args.connect_timeout
        ) as plc:
            transfer = deliver(transfer, plc, wait=args.wait, confirm_uncertain=args.confirm_uncertain)
    elif not args.dry_run:  # the robot PC's line protocol: limits checked before sending, step-limited approach
        with profile.client(host, port, connect_timeout_s=args.connect_timeout) as robot:
            transfer = deliver(transfer, robot, wait=args.wait, confirm_uncertain=args.confirm_uncertain)
    _print(transfer, args.json, args.dry_run)
    return 0


def _print(transfer: Transfer, as_json: bool, dry_run: bool = False) -> None:
    print(json.dumps(transfer.to_json(), allow_nan=False) if as_json else _summary(transfer, dry_run), flush=True)


def _summary(t: Transfer, dry_run: bool = False) -> str:
    acc = t.mapping.accuracy
    robot = "" if t.mapping.robot == "yumi" else f" ({t.mapping.robot})"
    lines = [
        f"transfer {t.id}: person score {t.estimate.person_score if t.estimate is not None else float('nan'):.2f}",
        f"  accuracy type II (twin -> robot twin{robot}): {acc.mean_pct:.2f} %",
        f"  verdict: {t.verdict.explain()}",
    ]
    if t.delivery is not None and t.robot_accuracy is not None:
        d = t.delivery
        lines.append(f"  delivered: cmd_seq {d.cmd_seq} acknowledged; round trip {d.round_trip_s * 1e3:.2f} ms")
        arrived = d.state == PlcState.AT_TARGET if t.mapping.robot == "yumi" else d.state == "AT_TARGET"
        moving = "" if arrived else " (robot still moving; --wait reports the arrival pose)"
        lines.append(f"  accuracy type II (read-back pose -> twin): {t.robot_accuracy.mean_pct:.2f} %{moving}")
        width = max(16, *map(len, t.mapping.joint_names))
        for name, qt, qa in zip(t.mapping.robot_joints(), t.mapping.q_rad, d.q_actual_rad, strict=True):
            lines.append(f"    {name:<{width}} target {np.degrees(qt):9.3f}°  actual {np.degrees(qa):9.3f}°")
    else:
        lines.append("  not sent (--dry-run)" if dry_run else "  not sent (uncertain: --confirm-uncertain sends it)")
    lines.append("  timings (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in t.timings_ms.items()))
    return "\n".join(lines)
