"""Robot profiles: YuMi (paper 001), InMoov (paper 000) and NAO (paper 002) behind one interface.

``get_profile("inmoov").map_skeleton(p, mirror=True)`` -> :class:`~pose2robot.robots.base.RobotMapping`.
See docs/robots.md.
"""

from __future__ import annotations

from functools import cache

from pose2robot.errors import InvalidInput
from pose2robot.robots.base import RobotMapping, RobotProfile

ROBOTS = ("yumi", "inmoov", "nao")
#: How each robot is named in text (reports, the operator page).
LABELS = {"yumi": "YuMi", "inmoov": "InMoov", "nao": "NAO"}

__all__ = ["LABELS", "ROBOTS", "RobotMapping", "RobotProfile", "get_profile"]


@cache
def get_profile(name: str) -> RobotProfile:
    """The profile of ``name`` (one of :data:`ROBOTS`), built once per process."""
    if name == "yumi":
        from pose2robot.robots.yumi import YumiProfile

        return YumiProfile()
    if name == "inmoov":
        from pose2robot.robots.inmoov import InmoovProfile

        return InmoovProfile()
    if name == "nao":
        from pose2robot.robots.nao import NaoProfile

        return NaoProfile()
    raise InvalidInput(f"robot must be one of {list(ROBOTS)}, got {name!r}")
