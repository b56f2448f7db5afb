"""The project's exception family.

Every message says what was wrong and what would be valid, so a CLI or the HTTP service can show it to a
person unchanged. Exit codes used by the CLI live here too, so every front end agrees on them.
"""

from __future__ import annotations


class Pose2RobotError(Exception):
    """Base class of every error pose2robot raises on purpose."""

    exit_code = 2


class InvalidInput(Pose2RobotError):
    """Input data (skeleton, joints, configuration) is malformed or out of its valid domain."""


class InvalidSkeleton(InvalidInput):
    """A skeleton is missing joints, has extra joints, non-finite values, degenerate geometry, ..."""


class InvalidImage(InvalidInput):
    """An image file is empty, corrupt, not an image, or too large."""


class JointLimitError(InvalidInput):
    """A joint value lies outside its limits (robot axis range or human range of motion)."""


class NoPersonDetected(Pose2RobotError):
    """The image was readable but no person was found in it."""

    exit_code = 3


class PlcError(Pose2RobotError):
    """The PLC is unreachable, did not acknowledge, or reported a fault."""

    exit_code = 4
