"""``pose2robot view``: both twins, the skeleton and the arm curves in a browser (meshcat, loopback)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

from pose2robot.cli.report_cmd import add_input_arguments, load_transfers
from pose2robot.errors import InvalidInput
from pose2robot.mapping.retarget import MappingConfig

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        description="Map an image or skeleton and show the human twin, the mapped skeleton, the YuMi twin "
        "and both arms' Bezier curves. Starts meshcat's server on 127.0.0.1, prints its URL and "
        "serves until Ctrl-C (or SIGTERM / SIGHUP; the meshcat server always stops with it); a JSON-lines "
        "--skeleton file is played pose by pose. With --html it writes a self-contained snapshot instead "
        "and exits. Exit 0 ok, 2 bad input or port in use, 3 no person.",
    )
    add_input_arguments(p)
    p.add_argument(
        "--port", type=int, default=None, help="browser port on 127.0.0.1 (default: the first free port from 7000)"
    )
    p.add_argument("--html", metavar="OUT.html", help="write a static HTML snapshot and exit")
    p.add_argument(
        "--interval",
        type=float,
        default=1.0,
        help="seconds between the poses of a JSON-lines skeleton file (default 1)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pose2robot.viewer.build import build_scene

    config = MappingConfig(mirror=args.mirror)
    if not args.interval > 0:
        raise InvalidInput(f"--interval must be > 0 seconds, got {args.interval}")
    loaded = load_transfers(args, config)
    scenes = [build_scene(transfer, mirror=config.mirror) for transfer, _, _ in loaded]
    if args.html:
        return _write_html(scenes, Path(args.html))
    from pose2robot.viewer.meshcat_view import MeshcatView

    with _stop_on_signals(), MeshcatView(port=args.port) as view:
        print(f"open {view.url()} in a browser; Ctrl-C to stop", flush=True)
        try:
            for k, scene in enumerate(scenes):
                view.show(scene)
                log.info("showing pose %d of %d (%s)", k + 1, len(scenes), scene.info["transfer_id"])
                if k + 1 < len(scenes):
                    time.sleep(args.interval)
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt as stop:
            print(f"viewer stopped{f' ({stop})' if str(stop) else ''}", file=sys.stderr)
    return 0


#: Signals that end the viewer like Ctrl-C does: ``kill`` / service managers, and a closed terminal.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[None]:
    """While inside: SIGTERM and SIGHUP raise KeyboardInterrupt (naming the signal), so the ``with`` blocks
    unwind and the meshcat server child is stopped; the previous handlers come back afterwards. (Their
    default action would end this process on the spot and leave the child holding the port.)"""
    if threading.current_thread() is not threading.main_thread():  # handlers can only be set there
        yield
        return

    def stop(signum: int, _frame: FrameType | None) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, stop) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _write_html(scenes: list, out: Path) -> int:
    from pose2robot.viewer.meshcat_view import static_html

    if len(scenes) != 1:
        raise InvalidInput(f"--html writes one pose; the input holds {len(scenes)} (split the file)")
    if out.is_dir():
        raise InvalidInput(f"--html {out} is a folder; give a file name such as scene.html")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(static_html(scenes[0]), encoding="utf-8")
    print(f"scene written to {out}")
    return 0
