"""``pose2robot serve``: the HTTP API and the operator page (docs/service.md)."""

from __future__ import annotations

import argparse
import logging

from pose2robot.cli.backend_arg import add_backend_argument
from pose2robot.cli.plc_cmds import parse_host_port
from pose2robot.errors import Pose2RobotError
from pose2robot.robots import ROBOTS

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        description="Serve the API (OpenAPI at /docs) and the operator page at /. Robot-moving endpoints "
        "need the bearer token from $POSE2ROBOT_TOKEN or --token-file; without one robot control is off. "
        "Runs until Ctrl-C. Exit 0 stopped, 2 bad option (e.g. --plc is not HOST:PORT).",
    )
    p.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1, loopback only)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    p.add_argument(
        "--robot", choices=ROBOTS, default="yumi", help="the cell's robot, the page's first choice (default yumi)"
    )
    p.add_argument(
        "--plc",
        "--robot-address",
        dest="plc",
        metavar="HOST:PORT",
        help="the robot's controller: YuMi's PLC (Modbus TCP), InMoov's / NAO's robot PC (line protocol; "
        "robot-sim listens on 5800 / 5810); no robot if omitted",
    )
    p.add_argument(
        "--token-file",
        metavar="FILE",
        help="file whose first line is the robot token (default: $POSE2ROBOT_TOKEN)",
    )
    add_backend_argument(p, extra=("none",), extra_help="; none: no estimator, semi-automatic mode only")
    p.add_argument("--weights", metavar="FILE", help="the backend's weights file (default: the shipped one)")
    p.add_argument("--mirror", action="store_true", help="operator faces the robot (left arm -> robot's right)")
    p.add_argument("--max-upload-mb", type=float, default=20.0, help="request body limit in MiB (default 20)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from pose2robot.service.app import create_app
    from pose2robot.service.config import ServiceConfig, load_token

    config = ServiceConfig(
        host=args.host,
        port=args.port,
        plc=parse_host_port(args.plc) if args.plc else None,
        token=load_token(args.token_file),
        mirror=args.mirror,
        robot=args.robot,
        max_upload_bytes=int(args.max_upload_mb * 2**20),
    )
    if not config.is_loopback:
        log.warning(
            "listening on %s: the service is reachable from other machines; robot control %s",
            config.host,
            "needs the token" if config.token else "is off (no token)",
        )
    if not args.verbose:
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)  # PlcError says it in one line
    estimator, error = _estimator(args)
    try:
        app = create_app(config, estimator=estimator, estimator_error=error)
        controller = "PLC" if args.robot == "yumi" else f"{args.robot} robot PC"
        print(
            f"pose2robot serve: http://{config.host}:{config.port}/ (API docs at /docs); "
            f"{controller} {args.plc or 'none'}; robot control {'on' if config.token else 'off (no token)'}",
            flush=True,
        )
        uvicorn.run(app, host=config.host, port=config.port, log_level="info" if args.verbose else "warning")
    finally:
        if estimator is not None:
            estimator.close()
    return 0


def _estimator(args: argparse.Namespace):  # noqa: ANN202
    """(estimator, None) or (None, why): a missing estimator leaves semi-automatic mode working."""
    if args.backend == "none":
        return None, "started with --backend none"
    from pose2robot.vision.estimator import make_estimator

    try:
        return make_estimator(args.backend, args.weights), None
    except (Pose2RobotError, ImportError) as exc:
        log.warning("no pose estimator (%s); photo uploads will answer 503", exc)
        return None, str(exc)
