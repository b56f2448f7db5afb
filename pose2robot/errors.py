"""The project's exception family.

Every message says what was wrong and what would be valid, so a CLI or the HTTP service can show it to a
person unchanged. Errors that are about a value carry it as fields too (``JointLimitError.joint``,
``.value``, ``.lower``, ``.upper``; ``PlcError.kind``, ``.address``, ``.fault_code``), so that a front end
can phrase them its own way and tests can assert on what went wrong rather than on wording. Exit codes
used by the CLI live here too, so every front end agrees on them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import Any


class Pose2RobotError(Exception):
    """Base class of every error pose2robot raises on purpose."""

    exit_code = 2

    def details(self) -> dict[str, Any]:
        """The error's fields, JSON-ready (empty for errors that carry only a message)."""
        return {}


class InvalidInput(Pose2RobotError):
    """Input data (skeleton, joints, configuration) is malformed or out of its valid domain."""


class InvalidSkeleton(InvalidInput):
    """A skeleton is missing joints, has extra joints, non-finite values, degenerate geometry, ..."""


class InvalidImage(InvalidInput):
    """An image file is empty, corrupt, not an image, or too large."""


@dataclass(frozen=True)
class LimitViolation:
    """One value outside its interval: ``joint`` (name) has ``value`` outside [``lower``, ``upper``], all in
    ``unit``. ``quantity`` says what was limited: ``"angle"`` (a robot axis), ``"step"`` (one command's
    travel: the interval is actual ± step limit), ``"swing"`` / ``"twist"`` (a human joint's range of
    motion). ``text`` is the phrase the message uses (a default is built from the fields)."""

    joint: str
    value: float
    lower: float
    upper: float
    unit: str = "rad"
    quantity: str = "angle"
    text: str = ""

    def __str__(self) -> str:
        if self.text:
            return self.text
        interval = f"[{self.lower:.6g}, {self.upper:.6g}] {self.unit}"
        return f"{self.joint} {self.quantity} = {self.value:.6g} {self.unit} is outside {interval}"

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("text")
        return {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in out.items()}


class JointLimitError(InvalidInput):
    """A joint value lies outside its limits (robot axis range, step limit or human range of motion).

    Fields of the first violation: ``joint``, ``value``, ``lower``, ``upper``, ``unit``, ``quantity``;
    ``violations``: every violation found (the first one included); ``context``: what was being checked."""

    def __init__(
        self,
        joint: str,
        value: float,
        lower: float,
        upper: float,
        *,
        unit: str = "rad",
        quantity: str = "angle",
        text: str = "",
        context: str = "",
        more: Sequence[LimitViolation] = (),
    ) -> None:
        first = LimitViolation(joint, float(value), float(lower), float(upper), unit, quantity, text)
        self.violations: tuple[LimitViolation, ...] = (first, *more)
        self.joint, self.value, self.lower, self.upper = first.joint, first.value, first.lower, first.upper
        self.unit, self.quantity, self.context = unit, quantity, context
        body = "; ".join(map(str, self.violations))
        super().__init__(f"{context}: {body}" if context else body)

    @classmethod
    def of(cls, violations: Sequence[LimitViolation], context: str = "") -> JointLimitError:
        """The error for a non-empty list of violations (the first one gives the fields)."""
        v = violations[0]
        return cls(
            v.joint,
            v.value,
            v.lower,
            v.upper,
            unit=v.unit,
            quantity=v.quantity,
            text=v.text,
            context=context,
            more=violations[1:],
        )

    def details(self) -> dict[str, Any]:
        return {"context": self.context, "violations": [v.as_dict() for v in self.violations]}


class NoPersonDetected(Pose2RobotError):
    """The image was readable but no person was found in it.

    Optional fields, where the estimator has them: ``person_score`` and the ``min_score`` it had to reach."""

    exit_code = 3

    def __init__(self, message: str, *, person_score: float | None = None, min_score: float | None = None) -> None:
        super().__init__(message)
        self.person_score, self.min_score = person_score, min_score

    def details(self) -> dict[str, Any]:
        if self.person_score is None:
            return {}
        return {"person_score": self.person_score, "min_score": self.min_score}


class UncertainPose(Pose2RobotError):
    """A transfer's verdict is ``uncertain`` (``pose2robot/verdict.py``) and sending it was not confirmed;
    nothing was sent. Fields: ``transfer_id`` and ``reasons`` (each ``{"cause", "measured", "threshold",
    "message"[, "joints"]}``, as ``Verdict.to_json()``)."""

    exit_code = 5

    def __init__(self, message: str, *, transfer_id: str, reasons: list[dict[str, Any]]) -> None:
        super().__init__(message)
        self.transfer_id, self.reasons = transfer_id, reasons

    def rephrased(self, message: str) -> UncertainPose:
        return UncertainPose(message, transfer_id=self.transfer_id, reasons=self.reasons)

    def details(self) -> dict[str, Any]:
        return {"transfer_id": self.transfer_id, "verdict": {"status": "uncertain", "reasons": self.reasons}}


class PlcErrorKind(StrEnum):
    """What went wrong on the robot link (``PlcError.kind``)."""

    UNREACHABLE = "unreachable"  #: no TCP connection within the reconnect time
    REFUSED = "refused"  #: the PLC answered a request with a Modbus exception (wrong unit id, address)
    NO_ACK = "no_ack"  #: a command was not acknowledged in time; not delivered
    FAULTED = "faulted"  #: the PLC reports a latched fault (fault_code, fault_joint)
    NOT_SCANNING = "not_scanning"  #: the PLC heartbeat (IR30) stopped changing
    HOLDING = "holding"  #: the PLC watchdog holds the robot (the PC heartbeat went stale)
    STATE_CHANGED = "state_changed"  #: the PLC's state changed underneath a move (restart, another writer)
    TIMEOUT = "timeout"  #: a move did not finish in time
    PROTOCOL = "protocol"  #: the PLC's input block breaks docs/plc.md
    NO_SPEED = "no_speed"  #: the PLC reports a 0 % speed override: the robot cannot move
    LISTEN = "listen"  #: the emulator cannot listen on its address


class PlcError(Pose2RobotError):
    """The PLC is unreachable, did not acknowledge, reported a fault, or changed state underneath a move.

    Fields: ``kind`` (:class:`PlcErrorKind`), ``address`` (``host:port``), and for a fault ``fault_code``
    (IR31 low byte) and ``fault_joint`` (URDF name or None)."""

    exit_code = 4

    def __init__(
        self,
        kind: PlcErrorKind,
        address: str,
        message: str,
        *,
        fault_code: int | None = None,
        fault_joint: str | None = None,
    ) -> None:
        super().__init__(message)
        self.kind, self.address = PlcErrorKind(kind), address
        self.fault_code, self.fault_joint = fault_code, fault_joint

    def rephrased(self, message: str) -> PlcError:
        """The same error (same fields) with another message, for a front end's own wording."""
        return PlcError(self.kind, self.address, message, fault_code=self.fault_code, fault_joint=self.fault_joint)

    def details(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": str(self.kind), "address": self.address}
        if self.fault_code is not None:
            out |= {"fault_code": self.fault_code, "fault_joint": self.fault_joint}
        return out


class MotionCancelled(Pose2RobotError):
    """A move was cancelled through its cancel hook; the robot was stopped (controlled stop) and holds.
    Raised by every robot's transport (YuMi's PLC client, InMoov's / NAO's robot-PC client).

    Fields: ``address`` (``host:port`` of the controller), ``cmd_seq`` of the last command delivered before
    the cancel (0 if none)."""

    def __init__(self, address: str, cmd_seq: int) -> None:
        super().__init__(f"robot controller {address}: the move was cancelled; the robot holds where it stopped")
        self.address, self.cmd_seq = address, cmd_seq

    def details(self) -> dict[str, Any]:
        return {"address": self.address, "cmd_seq": self.cmd_seq}
