"""The robot-PC line protocol (InMoov, NAO): one ASCII line per message over TCP (docs/robots.md).

Client -> robot PC::

    HELLO <robot> 1                    handshake (protocol version 1)
    SET <seq> <q_1> ... <q_n>          joint targets, rad, in the profile's joint order
    GET <seq>                          read the actual joints
    PING <seq>                         heartbeat (keeps the watchdog fed while idle)
    STOP <seq>                         hold where you are (target := actual)
    RESET <seq>                        clear a latched fault (watchdog)

Robot PC -> client::

    READY <robot> <n> <name_1,...,name_n>
    ACK <seq>
    STATE <seq> <OK|FAULT:<why>> <q_1> ... <q_n>
    PONG <seq>
    ERR <seq> <LIMIT|FORMAT|FAULT|ROBOT> <free text>

``seq`` is a client-chosen integer echoed in the answer. Numbers are written with ``repr`` (round-trip
exact). A SET outside the limits is refused whole (``ERR <seq> LIMIT ...``) and nothing moves.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pose2robot.errors import InvalidInput

VERSION = 1
MAX_LINE = 8192
REQUESTS = ("HELLO", "SET", "GET", "PING", "STOP", "RESET")
ANSWERS = ("READY", "ACK", "STATE", "PONG", "ERR")


class LinkedRobot(Protocol):
    """What the link's client and emulator need of a robot profile (``robots.base.RobotProfile`` is one):
    its name, joint order, home pose, limits and the limit check that runs before anything is sent."""

    name: str
    joint_names: tuple[str, ...]
    home_rad: np.ndarray
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_rad_s: np.ndarray

    def check_limits(self, q_rad: np.ndarray, context: str = "") -> np.ndarray: ...

    def limit_violations(self, q_rad: np.ndarray, tol_rad: float = 0.0) -> list[str]: ...


@dataclass(frozen=True, eq=False)
class Message:
    """A parsed line: ``kind`` (first word), ``seq`` (or -1), ``values`` (floats) and ``text`` (the rest)."""

    kind: str
    seq: int = -1
    values: np.ndarray | None = None
    text: str = ""


def encode(kind: str, seq: int | None = None, values: np.ndarray | None = None, text: str = "") -> bytes:
    parts = [kind]
    if seq is not None:
        parts.append(str(int(seq)))
    if text:
        parts.append(text.replace("°", " deg").encode("ascii", "replace").decode("ascii"))
    if values is not None:
        parts.extend(repr(float(v)) for v in values)
    line = " ".join(parts)
    if "\n" in line or len(line) >= MAX_LINE:
        raise InvalidInput(f"protocol line too long or contains a newline: {line[:80]!r}")
    return (line + "\n").encode("ascii")


def decode(line: bytes, n_joints: int | None = None) -> Message:
    """Parse one line (without or with its newline); ``n_joints``: the number of values SET/STATE carry."""
    try:
        words = line.decode("ascii").strip().split()
    except UnicodeDecodeError:
        raise InvalidInput("protocol lines must be ASCII") from None
    if not words:
        raise InvalidInput("empty protocol line")
    kind = words[0].upper()
    if kind not in REQUESTS + ANSWERS:
        raise InvalidInput(f"unknown message {words[0]!r}; expected one of {REQUESTS + ANSWERS}")
    if kind in ("HELLO", "READY"):
        return Message(kind, text=" ".join(words[1:]))
    if len(words) < 2 or not words[1].lstrip("-").isdigit():
        raise InvalidInput(f"{kind} needs an integer sequence number, got {' '.join(words[1:2])!r}")
    seq = int(words[1])
    rest = words[2:]
    if kind == "ERR":
        return Message(kind, seq, text=" ".join(rest))
    if kind == "STATE":
        text, rest = (rest[0], rest[1:]) if rest else ("", [])
        return Message(kind, seq, _values(rest, n_joints, kind), text)
    if kind == "SET":
        return Message(kind, seq, _values(rest, n_joints, kind))
    if rest:
        raise InvalidInput(f"{kind} takes only a sequence number, got extra {rest!r}")
    return Message(kind, seq)


def _values(words: list[str], n: int | None, kind: str) -> np.ndarray:
    try:
        v = np.array([float(w) for w in words])
    except ValueError:
        raise InvalidInput(f"{kind}: joint values must be numbers (rad), got {words[:4]!r}...") from None
    if n is not None and v.shape != (n,):
        raise InvalidInput(f"{kind}: expected {n} joint values, got {len(v)}")
    return v
