"""Reading and writing a weights file or training checkpoint (a ``torch.save`` dict; :mod:`.runtime` describes
its parts)."""

from __future__ import annotations

from pathlib import Path

import torch

from pose2robot.errors import Pose2RobotError


def read_weights(path: Path | str) -> dict:
    """The ``torch.save`` dict of a weights file or training checkpoint (Pose2RobotError when unreadable)."""
    try:
        return torch.load(Path(path), map_location="cpu", weights_only=False)
    except (OSError, RuntimeError, EOFError, ValueError) as exc:
        raise Pose2RobotError(f"cannot load PoseNet weights from {path}: {exc}") from None


def save_weights(state: dict, path: Path | str) -> None:
    """Atomic ``torch.save``: write ``path`` + ``.tmp`` beside it (creating the folder), then rename it over
    ``path``, so a crash never leaves a half-written weights file or checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    tmp.replace(path)
