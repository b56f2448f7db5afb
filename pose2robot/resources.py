"""Where the shipped assets (``models/``, ``weights/``) are found at run time.

In a source checkout or an editable install they sit beside the package (the repository root). A
regular ``pip install .`` copies them to ``<prefix>/share/pose2robot/`` (``[tool.setuptools.data-files]``
in ``pyproject.toml``). Nothing is ever downloaded.
"""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

from pose2robot.errors import Pose2RobotError

_ASSET_DIRS = ("models", "weights")


@cache
def asset_root() -> Path:
    """The folder that holds ``models/`` and ``weights/``."""
    candidates = [Path(__file__).resolve().parents[1], Path(sys.prefix) / "share" / "pose2robot"]
    for root in candidates:
        if (root / "models").is_dir():
            return root
    raise Pose2RobotError(
        "pose2robot's assets (models/, weights/) were not found; looked in "
        + ", ".join(str(c) for c in candidates)
        + ". Reinstall with `pip install -e .` from the repository."
    )


def asset_path(*parts: str) -> Path:
    """Path of a shipped asset, e.g. ``asset_path("models", "yumi", "yumi.urdf")``."""
    if not parts or parts[0] not in _ASSET_DIRS:
        raise ValueError(f"asset paths start with one of {_ASSET_DIRS}, got {parts!r}")
    path = asset_root().joinpath(*parts)
    if not path.exists():
        raise Pose2RobotError(f"shipped asset {path} is missing; the installation is incomplete")
    return path
