"""The BVH line protocol over TCP (paper 000's style; full description in docs/motion.md).

The stream is UTF-8 text, one ``\\n``-terminated line at a time:

1. the BVH header exactly as in a file: ``HIERARCHY`` ... ``MOTION``, ``Frames: N`` (N frames will follow;
   0 = open-ended live stream), ``Frame Time: dt`` (s);
2. one line per frame: either the C channel values of the hierarchy (plain BVH, as a mocap suit's software
   sends it) or ``C + 1`` numbers, the first being our frame counter (0, 1, 2, ...; lets the receiver count
   frames lost before they reached it);
3. optionally ``END n``: the sender has sent n frames and closes. A receiver that saw fewer reports the gap.

Pure functions here (text in, values out); sockets live in ``bvh_stream``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.sequences.bvh import BvhSkeleton, _header_value, _Lines, _parse_hierarchy

END = "END"


@dataclass(frozen=True, eq=False)
class StreamHeader:
    skeleton: BvhSkeleton
    n_frames: int  # announced frame count, 0 = open-ended
    frame_time_s: float


def encode_header(skeleton_text: str, n_frames: int, frame_time_s: float) -> str:
    """Header lines for a stream: ``skeleton_text`` is the HIERARCHY block (through its last ``}``)."""
    if not frame_time_s > 0 or n_frames < 0:
        raise InvalidInput(f"need frame_time_s > 0 and n_frames >= 0, got {frame_time_s}, {n_frames}")
    return f"{skeleton_text.rstrip()}\nMOTION\nFrames: {n_frames}\nFrame Time: {frame_time_s:.9g}\n"


def hierarchy_text(bvh_text_lines: Iterable[str]) -> str:
    """The HIERARCHY block of BVH text (everything before the ``MOTION`` line)."""
    out: list[str] = []
    for line in bvh_text_lines:
        if line.strip() == "MOTION":
            return "".join(out)
        out.append(line if line.endswith("\n") else line + "\n")
    raise InvalidInput("BVH text has no MOTION line")


def encode_frame(seq: int, values: np.ndarray) -> str:
    """One frame line with our counter: ``seq v1 .. vC`` (values as shortest round-trip floats)."""
    return f"{seq} " + " ".join(repr(float(v)) for v in values) + "\n"


def encode_end(n_sent: int) -> str:
    return f"{END} {n_sent}\n"


def read_header(lines: Iterable[str]) -> tuple[StreamHeader, _Lines]:
    """Parse the header from ``lines``; returns it and the line reader positioned at the first frame."""
    src = _Lines(lines)
    try:
        tokens = src.next_tokens()
    except InvalidInput:
        raise InvalidInput("BVH stream closed before its header; it must start with HIERARCHY") from None
    if tokens != ["HIERARCHY"]:
        raise src.error(f"a BVH stream must start with HIERARCHY, got {' '.join(tokens)!r}")
    skeleton = _parse_hierarchy(src)
    frames = _header_value(src, "Frames:")
    if not frames.isdigit():
        raise src.error(f"Frames must be a non-negative integer (0 = open-ended), got {frames!r}")
    try:
        frame_time = float(_header_value(src, "Frame Time:"))
    except ValueError:
        raise src.error("Frame Time must be a number of seconds") from None
    if not frame_time > 0:
        raise src.error(f"Frame Time must be > 0 s, got {frame_time}")
    return StreamHeader(skeleton, int(frames), frame_time), src


@dataclass(frozen=True, eq=False)
class FrameLine:
    """A parsed frame line: ``seq`` (None for plain BVH lines) and the C channel values."""

    seq: int | None
    values: np.ndarray


def parse_line(line: str, n_channels: int, line_number: int) -> FrameLine | int:
    """A frame line -> :class:`FrameLine`; an ``END n`` line -> n. InvalidInput names the line."""
    tokens = line.split()
    if tokens and tokens[0] == END:
        if len(tokens) != 2 or not tokens[1].isdigit():
            raise InvalidInput(f"BVH stream line {line_number}: expected 'END <frames sent>', got {line.strip()!r}")
        return int(tokens[1])
    if len(tokens) not in (n_channels, n_channels + 1):
        raise InvalidInput(
            f"BVH stream line {line_number}: expected {n_channels} channel values (or a frame counter and "
            f"{n_channels} values), got {len(tokens)} tokens"
        )
    try:
        values = np.array(tokens, dtype=float)
    except ValueError:
        raise InvalidInput(f"BVH stream line {line_number}: values must be numbers") from None
    if not np.all(np.isfinite(values)):
        raise InvalidInput(f"BVH stream line {line_number}: values must be finite")
    if len(tokens) == n_channels:
        return FrameLine(None, values)
    seq = values[0]
    if seq < 0 or seq != int(seq):
        raise InvalidInput(f"BVH stream line {line_number}: frame counter must be a non-negative integer")
    return FrameLine(int(seq), values[1:])
