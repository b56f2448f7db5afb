"""BVH motion-capture files: parser and vectorised forward kinematics.

A BVH file has a ``HIERARCHY`` (a tree of ``ROOT``/``JOINT`` nodes, each with an ``OFFSET`` to its parent
and ``CHANNELS``; leaves may carry an ``End Site`` with an ``OFFSET`` only) and a ``MOTION`` block
(``Frames: F``, ``Frame Time: dt`` in seconds, then F lines of C numbers, the channels of all joints in
hierarchy order).

Conventions implemented (the usual BVH reading, as in Blender's and CMU's readers):

* Each node's local transform is ``T_parent_node = Trans(t) · Rot(R)``. ``t`` is the node's OFFSET, except
  that an axis with a position channel takes the channel value instead (files that animate every joint's
  translation, e.g. Bandai-Namco, store the offset itself in those channels; the root's channels carry the
  global translation). Position units are the file's (often cm).
* Rotation channels are Euler angles in degrees, composed **in the listed order, intrinsic**:
  ``CHANNELS 3 Zrotation Xrotation Yrotation`` with values (a, b, c) gives ``R = Rz(a) · Rx(b) · Ry(c)``,
  i.e. ``scipy.spatial.transform.Rotation.from_euler("ZXY", [a, b, c], degrees=True)``.
* World pose: ``T_world_node = T_world_parent · T_parent_node``; a node's world position is the origin of
  ``T_world_node``. An End Site has no rotation: its position is ``T_world_parent · offset``.

End Sites are nodes of the skeleton too (named ``<parent>/End``; they have no channels), so
:func:`bvh_world_positions` returns them (e.g. the top of the head where a rig puts one there).

The parser reads an iterable of lines (a gzip stream or a plain file is read line by line, never loaded
twice) and reports malformed input as :class:`~pose2robot.errors.InvalidInput` naming the line.
"""

from __future__ import annotations

import gzip
import io
import warnings
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput

_POSITION = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
_ROTATION = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
END_SITE_SUFFIX = "/End"


@dataclass(frozen=True, eq=False)
class BvhSkeleton:
    """The static part of a BVH file: the node tree and the channel layout of a motion row.

    ``names[i]``, ``parents[i]`` (-1 for a root; parents precede children), ``offsets[i]`` (3,) in file
    units, ``channels[i]`` (tuple of channel names in file order, empty for End Sites) and
    ``channel_start[i]`` (index of the node's first channel in a motion row). ``is_end_site[i]`` marks
    End Sites. ``n_channels`` is the length of a motion row.
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    channel_start: tuple[int, ...]
    is_end_site: tuple[bool, ...]

    def __post_init__(self) -> None:
        n = len(self.names)
        offsets = np.asarray(self.offsets, dtype=float).reshape(n, 3)
        offsets.setflags(write=False)
        object.__setattr__(self, "offsets", offsets)
        sizes = {len(self.parents), len(self.channels), len(self.channel_start), len(self.is_end_site)}
        if sizes != {n}:
            raise InvalidInput("BvhSkeleton fields must all have one entry per node")
        for i, p in enumerate(self.parents):
            if not -1 <= p < i:
                raise InvalidInput(f"BVH node {self.names[i]!r}: parent index {p} must precede it (or be -1)")

    @property
    def n_channels(self) -> int:
        return sum(len(c) for c in self.channels)

    def index(self, name: str) -> int:
        """Index of the node called ``name``; :class:`InvalidInput` listing a few names if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise InvalidInput(
                f"BVH skeleton has no joint {name!r}; it has {len(self.names)} nodes, e.g. {self.names[:8]}"
            ) from None

    def children(self, i: int) -> tuple[int, ...]:
        return tuple(k for k, p in enumerate(self.parents) if p == i)


class _Lines:
    """Line iterator that keeps the 1-based number of the last line read (for error messages)."""

    def __init__(self, lines: Iterable[str]) -> None:
        self._it = iter(lines)
        self.number = 0

    def next_tokens(self) -> list[str]:
        """Tokens of the next non-blank line; InvalidInput at end of input."""
        for line in self._it:
            self.number += 1
            tokens = line.split()
            if tokens:
                return tokens
        raise InvalidInput(f"BVH ends unexpectedly after line {self.number}")

    def rest(self) -> Iterator[str]:
        for line in self._it:
            self.number += 1
            yield line

    def error(self, what: str) -> InvalidInput:
        return InvalidInput(f"BVH line {self.number}: {what}")


def _floats(lines: _Lines, tokens: list[str], n: int, what: str) -> list[float]:
    if len(tokens) != n:
        raise lines.error(f"{what} needs {n} numbers, got {len(tokens)}: {' '.join(tokens)!r}")
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise lines.error(f"{what} values must be numbers, got {' '.join(tokens)!r}") from None


def _parse_channels(lines: _Lines, tokens: list[str]) -> tuple[str, ...]:
    if len(tokens) < 2 or not tokens[1].isdigit() or len(tokens) != 2 + int(tokens[1]):
        raise lines.error(f"expected 'CHANNELS n name1 .. name_n', got {' '.join(tokens)!r}")
    names = tuple(tokens[2:])
    for name in names:
        if name not in _POSITION and name not in _ROTATION:
            raise lines.error(f"unknown channel {name!r}; valid: {sorted(_POSITION) + sorted(_ROTATION)}")
    if len(set(names)) != len(names):
        raise lines.error(f"channel listed twice in {' '.join(names)!r}")
    return names


def _parse_hierarchy(lines: _Lines) -> BvhSkeleton:
    """Parse from just after ``HIERARCHY`` up to (and including) the ``MOTION`` keyword."""
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    end_site: list[bool] = []
    stack: list[int] = []  # indices of the nodes whose '{' is open
    has_channels: set[int] = set()
    pending: int | None = None  # node declared, waiting for its '{'
    while True:
        tokens = lines.next_tokens()
        key = tokens[0]
        if key in ("ROOT", "JOINT", "End"):
            if pending is not None:
                raise lines.error(f"expected '{{' after the declaration of {names[pending]!r}")
            if key == "End":
                if tokens[1:] != ["Site"] or not stack:
                    raise lines.error("expected 'End Site' inside a joint")
                name = names[stack[-1]] + END_SITE_SUFFIX
            else:
                if len(tokens) != 2:
                    raise lines.error(f"expected '{key} <name>', got {' '.join(tokens)!r}")
                if (key == "ROOT") != (not stack):
                    raise lines.error("ROOT must be top level and JOINT must be inside a joint")
                name = tokens[1]
            if stack and end_site[stack[-1]]:
                raise lines.error("an End Site cannot have children")
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([])
            channels.append(())
            end_site.append(key == "End")
            pending = len(names) - 1
        elif key == "{":
            if pending is None:
                raise lines.error("'{' without a ROOT/JOINT/End Site before it")
            stack.append(pending)
            pending = None
        elif key == "}":
            if not stack:
                raise lines.error("unbalanced '}'")
            node = stack.pop()
            if not offsets[node]:
                raise lines.error(f"{names[node]!r} has no OFFSET")
            if not end_site[node] and node not in has_channels:
                raise lines.error(f"joint {names[node]!r} has no CHANNELS line")
        elif key == "OFFSET":
            if not stack or offsets[stack[-1]]:
                raise lines.error("OFFSET must appear once inside a joint")
            offsets[stack[-1]] = _floats(lines, tokens[1:], 3, "OFFSET")
        elif key == "CHANNELS":
            if not stack or end_site[stack[-1]] or stack[-1] in has_channels:
                raise lines.error("CHANNELS must appear once inside a ROOT/JOINT (not in an End Site)")
            channels[stack[-1]] = _parse_channels(lines, tokens)
            has_channels.add(stack[-1])
        elif key == "MOTION":
            if stack or pending is not None or not names:
                raise lines.error("MOTION before the hierarchy is complete (missing '}' or no ROOT)")
            break
        else:
            raise lines.error(f"unexpected {key!r} in HIERARCHY")
    starts = np.concatenate([[0], np.cumsum([len(c) for c in channels])[:-1]]).astype(int)
    return BvhSkeleton(
        tuple(names),
        tuple(parents),
        np.array(offsets),
        tuple(channels),
        tuple(int(s) for s in starts),
        tuple(end_site),
    )


def _header_value(lines: _Lines, label: str) -> str:
    tokens = lines.next_tokens()
    text = " ".join(tokens)
    if not text.startswith(label) or len(text) <= len(label):
        raise lines.error(f"expected '{label} <value>', got {text!r}")
    return text[len(label) :].strip()


def _parse_motion(lines: _Lines, n_channels: int) -> tuple[np.ndarray, float]:
    frames_text = _header_value(lines, "Frames:")
    if not frames_text.isdigit():
        raise lines.error(f"Frames must be a non-negative integer, got {frames_text!r}")
    n_frames = int(frames_text)
    try:
        frame_time = float(_header_value(lines, "Frame Time:"))
    except ValueError:
        raise lines.error("Frame Time must be a number of seconds") from None
    if not frame_time > 0:
        raise lines.error(f"Frame Time must be > 0 s, got {frame_time}")
    first_line = lines.number + 1
    rows = [line for line in lines.rest() if line.strip()]
    if len(rows) != n_frames:
        raise InvalidInput(f"BVH declares Frames: {n_frames} but has {len(rows)} motion lines")
    try:  # fast path; numpy raises (or warns and stops) at a non-number: the slow path below says where
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            flat = np.fromstring(" ".join(rows), sep=" ") if rows else np.zeros(0)
    except ValueError:
        flat = np.zeros(0)
    if flat.size != n_frames * n_channels or not np.all(np.isfinite(flat)):
        for k, row in enumerate(rows):  # slow path: find the offending line
            try:
                values = np.array(row.split(), dtype=float)
            except ValueError:
                values = np.full(0, np.nan)
            if values.size != n_channels or not np.all(np.isfinite(values)):
                raise InvalidInput(
                    f"BVH motion line {k + 1} of {n_frames} (file line >= {first_line + k}): expected "
                    f"{n_channels} finite numbers (the hierarchy's channels), got {len(row.split())} tokens"
                )
    return flat.reshape(n_frames, n_channels), frame_time


def read_bvh(lines: Iterable[str]) -> tuple[BvhSkeleton, np.ndarray, float]:
    """Parse BVH text given as lines. Returns ``(skeleton, motion (F, C) float64, frame_time_s)``."""
    src = _Lines(lines)
    try:
        tokens = src.next_tokens()
    except InvalidInput:
        raise InvalidInput("BVH is empty; a BVH file starts with HIERARCHY") from None
    if tokens != ["HIERARCHY"]:
        raise src.error(f"a BVH file must start with HIERARCHY, got {' '.join(tokens)!r}")
    skeleton = _parse_hierarchy(src)
    motion, frame_time = _parse_motion(src, skeleton.n_channels)
    return skeleton, motion, frame_time


def parse_bvh(text: str) -> tuple[BvhSkeleton, np.ndarray, float]:
    """Parse BVH text. Returns ``(skeleton, motion (F, C), frame_time_s)``."""
    return read_bvh(io.StringIO(text))


def load_bvh(path: str | Path) -> tuple[BvhSkeleton, np.ndarray, float]:
    """Read a ``.bvh`` or gzip-compressed ``.bvh.gz`` file (detected from its magic bytes)."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"BVH file {str(path)!r} does not exist")
    with path.open("rb") as raw:
        gz = raw.read(2) == b"\x1f\x8b"
    opener = gzip.open if gz else open
    try:
        with opener(path, "rt", encoding="utf-8", errors="strict") as stream:
            return read_bvh(stream)
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise InvalidInput(f"BVH file {str(path)!r} cannot be read as text: {exc}") from None
    except InvalidInput as exc:
        raise InvalidInput(f"{path.name}: {exc}") from None


def local_rotations(skeleton: BvhSkeleton, motion: np.ndarray, node: int) -> Rotation:
    """(F,) local rotations of ``node`` from its rotation channels (identity when it has none)."""
    chans = skeleton.channels[node]
    start = skeleton.channel_start[node]
    cols = [start + k for k, c in enumerate(chans) if c in _ROTATION]
    if not cols:
        return Rotation.identity(len(motion))
    seq = "".join(_ROTATION[c] for c in chans if c in _ROTATION)
    return Rotation.from_euler(seq, motion[:, cols], degrees=True)


def local_translations(skeleton: BvhSkeleton, motion: np.ndarray, node: int) -> np.ndarray:
    """(F, 3) translation of ``node`` in its parent frame: OFFSET, overridden by position channels."""
    t = np.repeat(skeleton.offsets[node][None, :], len(motion), axis=0)
    start = skeleton.channel_start[node]
    for k, c in enumerate(skeleton.channels[node]):
        if c in _POSITION:
            t[:, _POSITION[c]] = motion[:, start + k]
    return t


def bvh_world_pose(
    skeleton: BvhSkeleton, motion: np.ndarray, nodes: Sequence[int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, N, 3) in file units and world rotations (F, N, 3, 3) of all N nodes.

    Vectorised over frames: one pass over the tree in parent-first order,
    ``R_w[i] = R_w[p] · R_local[i]`` and ``p_w[i] = p_w[p] + R_w[p] · t_local[i]`` (End Sites: identity
    local rotation). ``nodes``: compute only these (with every ancestor among them; the rest stay 0) —
    a live stream needs ~25 of a 100-node rig per frame.
    """
    motion = np.asarray(motion, dtype=float)
    if motion.ndim != 2 or motion.shape[1] != skeleton.n_channels:
        raise InvalidInput(
            f"motion must be (frames, {skeleton.n_channels}) for this skeleton, got shape {motion.shape}"
        )
    n_frames, n_nodes = len(motion), len(skeleton.names)
    positions = np.zeros((n_frames, n_nodes, 3))
    rot_world = np.zeros((n_frames, n_nodes, 3, 3))
    todo = range(n_nodes) if nodes is None else sorted(set(nodes))
    for i in todo:
        parent = skeleton.parents[i]
        if nodes is not None and parent >= 0 and parent not in todo:
            raise InvalidInput(f"bvh_world_pose: node {skeleton.names[i]!r} needs its parent in nodes")
        t = local_translations(skeleton, motion, i)
        r_local = local_rotations(skeleton, motion, i).as_matrix().reshape(n_frames, 3, 3)
        if parent < 0:
            positions[:, i] = t
            rot_world[:, i] = r_local
        else:
            positions[:, i] = positions[:, parent] + np.einsum("fab,fb->fa", rot_world[:, parent], t)
            rot_world[:, i] = rot_world[:, parent] @ r_local
    return positions, rot_world


def bvh_world_positions(skeleton: BvhSkeleton, motion: np.ndarray) -> np.ndarray:
    """World positions (F, N, 3) of all N nodes (End Sites included) for every frame, in file units."""
    return bvh_world_pose(skeleton, motion)[0]
