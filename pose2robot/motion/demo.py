"""A demonstration: a joint time series recorded from any source (``pose2robot record``), as JSON.

::

    {"format": "pose2robot.demonstration/1", "source": "bvh:dataset-1_slash_normal_001.bvh.gz",
     "joint_names": ["yumi_joint_1_l", ...14, canonical order], "units": {"t": "s", "q": "rad"},
     "t_s": [0.0, 0.0333, ...], "q_rad": [[14 values], ...]}

``t_s`` starts at 0 and strictly increases; every row of ``q_rad`` is within ABB's limits.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.yumi.joints import URDF_JOINT_NAMES, limit_violations

FORMAT = "pose2robot.demonstration/1"


@dataclass(frozen=True, eq=False)
class Demonstration:
    """``t_s`` (N,) s from 0, strictly increasing; ``q_rad`` (N, 14) canonical order; ``source`` text."""

    t_s: np.ndarray
    q_rad: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float)
        q = np.asarray(self.q_rad, dtype=float)
        if t.ndim != 1 or len(t) < 2 or q.shape != (len(t), 14):
            raise InvalidInput(f"a demonstration needs >= 2 samples: t_s (N,), q_rad (N, 14); got {t.shape}, {q.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
            raise InvalidInput("demonstration t_s must be finite and strictly increasing")
        bad = [k for k in range(len(q)) if limit_violations(q[k])]
        if bad:
            raise InvalidInput(
                f"demonstration samples {bad[:5]} are outside the joint limits: {limit_violations(q[bad[0]])[0]}"
            )
        object.__setattr__(self, "t_s", t - t[0])
        object.__setattr__(self, "q_rad", q)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "source": self.source,
            "joint_names": list(URDF_JOINT_NAMES),
            "units": {"t": "s", "q": "rad"},
            "t_s": [round(float(v), 6) for v in self.t_s],
            "q_rad": [[round(float(v), 7) for v in row] for row in self.q_rad],
        }

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json()) + "\n")


def load_demonstration(path: str | Path) -> Demonstration:
    """Read a demonstration JSON (see the module doc); InvalidInput naming what is wrong."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise InvalidInput(f"cannot read demonstration {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"demonstration {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InvalidInput(f'{path}: not a demonstration (expected "format": "{FORMAT}"; see docs/motion.md)')
    if data.get("joint_names") != list(URDF_JOINT_NAMES):
        raise InvalidInput(f"{path}: joint_names must be the 14 YuMi joints in order {list(URDF_JOINT_NAMES)}")
    try:
        t, q = np.array(data["t_s"], dtype=float), np.array(data["q_rad"], dtype=float)
    except (KeyError, ValueError, TypeError):
        raise InvalidInput(f"{path}: t_s must be a list of numbers and q_rad a list of 14-number rows") from None
    try:
        return Demonstration(t, q, str(data.get("source", "")))
    except InvalidInput as exc:
        raise InvalidInput(f"{path}: {exc}") from None
