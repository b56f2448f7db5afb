"""``--backend``: the pose estimator option every command that estimates from images shares."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from pose2robot.vision.backend_names import BACKENDS, DEFAULT_BACKEND, DEPRECATED_BACKENDS

BACKEND_HELP = (
    "pose estimator: blazepose (default: the shipped, fine-tuned BlazePose GHUM behind MediaPipe's person "
    "detector, the most accurate, docs/vision.md), posenet (our from-scratch network: faster, less accurate; "
    "'ours' is its deprecated name and still works) or mediapipe (Google's, if installed)"
)


def add_backend_argument(p: argparse.ArgumentParser, extra: Sequence[str] = (), extra_help: str = "") -> None:
    """Add ``--backend`` (default :data:`DEFAULT_BACKEND`) with the backends, their deprecated aliases and
    ``extra`` choices (e.g. ``none`` for ``serve``), ``extra_help`` appended to the help."""
    choices = (*BACKENDS, *extra, *DEPRECATED_BACKENDS)
    p.add_argument("--backend", choices=choices, default=DEFAULT_BACKEND, help=BACKEND_HELP + extra_help)
