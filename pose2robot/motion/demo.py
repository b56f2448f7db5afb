"""A taught demonstration: joint angles of one robot over time (paper 002's recorded motion), as JSON.

::

    {"format": "pose2robot.demonstration/1", "robot": "yumi", "source": "bvh:dataset-1_slash_normal_001.bvh.gz",
     "joint_names": ["yumi_joint_1_l", ...14, canonical order], "units": {"t": "s", "q": "rad"},
     "t_s": [0.0, 0.0333, ...], "q_rad": [[14 values], ...]}

``robot`` is the profile (``yumi``, ``inmoov``, ``nao``; a file without it is a YuMi demonstration, as
written before robots had profiles) and ``joint_names`` its joints in the profile's order; ``t_s`` starts at
0 and strictly increases; every row of ``q_rad`` is within that robot's limits. The files that follow a
demonstration (time function, optimise report) carry the same ``robot``: :func:`resolve_robot` refuses a
``--robot`` that contradicts a file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.motion.limits import motion_limits
from pose2robot.twins.yumi.joints import limit_violations

FORMAT = "pose2robot.demonstration/1"


def robot_joint_names(robot: str) -> tuple[str, ...]:
    """The joint order of a robot profile (InvalidInput naming the valid robots for another name)."""
    from pose2robot.robots import ROBOTS

    if robot not in ROBOTS:
        raise InvalidInput(f"robot must be one of {list(ROBOTS)}, got {robot!r}")
    return motion_limits(robot).joint_names


def resolve_robot(found: str, requested: str | None, what: str) -> str:
    """The robot of a file (``found``) unless ``--robot`` (``requested``) says otherwise: then InvalidInput."""
    if requested is not None and requested != found:
        raise InvalidInput(
            f"{what} is for the {found} ({len(robot_joint_names(found))} joints), not the {requested}: "
            f"drop --robot or pass --robot {found}"
        )
    return found


def _violations(robot: str, q: np.ndarray) -> list[str]:
    if robot == "yumi":
        return limit_violations(q)
    from pose2robot.robots import get_profile

    return get_profile(robot).limit_violations(q)


@dataclass(frozen=True, eq=False)
class Demonstration:
    """``t_s`` (N,) s from 0, strictly increasing; ``q_rad`` (N, n) in the robot's joint order; ``source``
    text; ``robot`` the profile name (default yumi, 14 joints)."""

    t_s: np.ndarray
    q_rad: np.ndarray
    source: str = ""
    robot: str = "yumi"

    def __post_init__(self) -> None:
        n = len(robot_joint_names(self.robot))
        t = np.asarray(self.t_s, dtype=float)
        q = np.asarray(self.q_rad, dtype=float)
        if t.ndim != 1 or len(t) < 2 or q.shape != (len(t), n):
            raise InvalidInput(
                f"a {self.robot} demonstration needs >= 2 samples: t_s (N,), q_rad (N, {n}); got {t.shape}, {q.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
            raise InvalidInput("demonstration t_s must be finite and strictly increasing")
        bad = [k for k in range(len(q)) if _violations(self.robot, q[k])]
        if bad:
            raise InvalidInput(
                f"demonstration samples {bad[:5]} are outside the joint limits: {_violations(self.robot, q[bad[0]])[0]}"
            )
        object.__setattr__(self, "t_s", t - t[0])
        object.__setattr__(self, "q_rad", q)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    @property
    def joint_names(self) -> tuple[str, ...]:
        return robot_joint_names(self.robot)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "robot": self.robot,
            "source": self.source,
            "joint_names": list(self.joint_names),
            "units": {"t": "s", "q": "rad"},
            "t_s": [round(float(v), 6) for v in self.t_s],
            "q_rad": [[round(float(v), 7) for v in row] for row in self.q_rad],
        }

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json()) + "\n")


def load_demonstration(path: str | Path, robot: str | None = None) -> Demonstration:
    """Read a demonstration JSON (see the module doc); InvalidInput naming what is wrong. ``robot``: the
    robot the caller expects (``--robot``); a file for another robot is refused."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise InvalidInput(f"cannot read demonstration {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"demonstration {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InvalidInput(f'{path}: not a demonstration (expected "format": "{FORMAT}"; see docs/motion.md)')
    found = data.get("robot", "yumi")
    try:
        names = robot_joint_names(str(found))
    except InvalidInput as exc:
        raise InvalidInput(f"{path}: {exc}") from None
    found = resolve_robot(str(found), robot, f"demonstration {path}")
    if data.get("joint_names") != list(names):
        what = "14 YuMi joints" if found == "yumi" else f"{len(names)} {found} joints"
        raise InvalidInput(f"{path}: joint_names must be the {what} in order {list(names)}")
    try:
        t, q = np.array(data["t_s"], dtype=float), np.array(data["q_rad"], dtype=float)
    except (KeyError, ValueError, TypeError):
        raise InvalidInput(
            f"{path}: t_s must be a list of numbers and q_rad a list of {len(names)}-number rows"
        ) from None
    try:
        return Demonstration(t, q, str(data.get("source", "")), found)
    except InvalidInput as exc:
        raise InvalidInput(f"{path}: {exc}") from None
