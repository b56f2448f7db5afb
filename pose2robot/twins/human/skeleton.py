"""The 15-joint skeleton as a typed value: validation, mirroring and JSON I/O.

A skeleton is a (15, 3) array of joint positions in ``HumanJoint`` order, in any rigid frame and at any
uniform scale (the twin keeps its own segment lengths). It is validated once, where it enters (JSON, an
estimator's result, a caller's array: :meth:`Skeleton.of`), and travels inward as a :class:`Skeleton`, so
the stages behind that boundary never check it again. JSON form::

    {"joints": {"pelvis": [x, y, z], "neck": [...], ...15 names...}, "units": "m",
     "hands": {"left": {"index": [x, y, z], "pinky": [...], "thumb": [...]}, "right": {...}}}

``units`` is one of :data:`UNIT_TO_M` (default ``m``); positions are converted to metres. ``hands`` is
optional (either side may be absent): three hand points per side in the joints' frame and units, from
which the twin builds a hand frame (:mod:`.hands`).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.hands import hands_to_json, mirror_hands, parse_hands_json, validate_hands
from pose2robot.twins.human.joints import JOINT_NAMES, MIRROR_INDEX, PARENT, HumanJoint

#: Length units a skeleton (JSON ``units``, a BVH file's unit guess in ``sequences.mocap``) may be in.
UNIT_TO_M: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
#: Two joints closer than this fraction of the skeleton's size count as coincident.
COINCIDENT_FRACTION = 1e-3
#: A joint farther than this from the joints' median, in units of the median joint's distance, is misplaced.
OUTLIER_RATIO = 1.0 / COINCIDENT_FRACTION
#: Largest coordinate magnitude (m): 1000 km; beyond it a number is a unit or data error, not a position.
MAX_COORDINATE_M = 1e6
_CHILDREN = np.array([j for j, parent in PARENT.items() if parent is not None])
_PARENTS = np.array([parent for parent in PARENT.values() if parent is not None])
#: Reflection x -> -x of a skeleton's own frame (with the left/right swap, ``mirror_skeleton``).
_REFLECT_X = np.array([-1.0, 1.0, 1.0])


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint positions ``p_m`` (15, 3, read-only), metres, ``HumanJoint`` order, frame given by the producer.

    Constructing one validates it (``InvalidSkeleton`` otherwise, see :func:`validate_positions`); it is
    array-like (``np.asarray(skeleton)`` is ``p_m``) so numpy code reads it directly. ``hands_m``: optional
    hand points per side (side -> (3, 3) index, pinky, thumb; same frame, metres; :mod:`.hands`), validated
    against the joints (:func:`.hands.validate_hands`); empty when the producer saw no hands.
    """

    p_m: np.ndarray
    hands_m: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = np.array(self.p_m, dtype=float)
        validate_positions(p)
        p.setflags(write=False)
        object.__setattr__(self, "p_m", p)
        if self.hands_m:
            size = float(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1)))
            object.__setattr__(self, "hands_m", validate_hands(p, self.hands_m, size))

    @classmethod
    def of(cls, p: Skeleton | ArrayLike) -> Skeleton:
        """``p`` itself if it is a Skeleton (already valid), else a validated Skeleton of the array."""
        return p if isinstance(p, Skeleton) else cls(np.asarray(p, dtype=float))

    def __getitem__(self, joint: HumanJoint | int) -> np.ndarray:
        p_joint: np.ndarray = self.p_m[joint]
        return p_joint

    def __array__(self, dtype: DTypeLike | None = None, copy: bool | None = None) -> np.ndarray:
        if copy:
            return np.array(self.p_m, dtype=dtype)
        return self.p_m if dtype is None else self.p_m.astype(dtype, copy=False)

    def mirrored(self) -> Skeleton:
        """The mirror image (:func:`mirror_skeleton`), hands mirrored and swapped too."""
        return Skeleton(mirror_skeleton(self.p_m), mirror_hands(self.hands_m))

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {
            "joints": {name: [float(v) for v in self.p_m[i]] for i, name in enumerate(JOINT_NAMES)},
            "units": "m",
        }
        if self.hands_m:
            doc["hands"] = hands_to_json(self.hands_m)
        return doc


def mirror_skeleton(p: ArrayLike) -> np.ndarray:
    """Reflect (..., 15, 3) skeleton positions (x -> -x of their frame) and swap left/right joint labels.

    The person's left arm becomes the mirror image's right arm: an operator facing the robot
    (``MappingConfig(mirror=True)``) drives it like a mirror.
    """
    reflected = np.asarray(p, dtype=float) * _REFLECT_X
    mirrored: np.ndarray = reflected[..., MIRROR_INDEX, :]
    return mirrored


#: Joint pairs that define the torso frames and so must not coincide (besides every segment).
_TORSO_PAIRS = ((HumanJoint.LEFT_HIP, HumanJoint.RIGHT_HIP), (HumanJoint.LEFT_SHOULDER, HumanJoint.RIGHT_SHOULDER))
_PAIR_A = np.concatenate([_PARENTS, [a for a, _ in _TORSO_PAIRS]]).astype(int)
_PAIR_B = np.concatenate([_CHILDREN, [b for _, b in _TORSO_PAIRS]]).astype(int)


def validate_positions(p: np.ndarray) -> None:
    """Raise ``InvalidSkeleton`` unless ``p`` is a finite, non-degenerate (15, 3) skeleton.

    Finite: every coordinate a number within :data:`MAX_COORDINATE_M`. Degenerate: all joints at one point,
    a joint far outside the body (farther from the joints' median than :data:`OUTLIER_RATIO` times the
    typical joint: a wrong coordinate, which would otherwise make every other pair look coincident), a
    segment of (near) zero length, or coincident left/right hips or shoulders (the torso frames need them),
    each judged relative to the skeleton's size so that any uniform scale of a valid skeleton is valid. The
    arithmetic is scaled first, so that no intermediate overflows (no numpy warnings).
    """
    if p.shape != (len(JOINT_NAMES), 3):
        raise InvalidSkeleton(f"a skeleton has {len(JOINT_NAMES)} joints with 3 coordinates each, got shape {p.shape}")
    bad = [JOINT_NAMES[i] for i in range(len(p)) if not np.all(np.isfinite(p[i]))]
    if bad:
        raise InvalidSkeleton(f"non-finite coordinates (NaN or inf) at joint(s) {', '.join(bad)}")
    far = [JOINT_NAMES[i] for i in range(len(p)) if np.max(np.abs(p[i])) > MAX_COORDINATE_M]
    if far:
        worst = float(np.max(np.abs(p)))
        raise InvalidSkeleton(
            f"joint(s) {', '.join(far)}: a coordinate of {worst:.3g} m is beyond ±{MAX_COORDINATE_M:.0e} m; "
            'positions are metres (or the JSON "units") in a frame near the person'
        )
    u = p / max(float(np.max(np.abs(p))), np.finfo(float).tiny)  # every |u| <= 1: sums cannot overflow
    centred = u - u.mean(axis=0)
    extent = float(np.max(np.abs(centred)))
    if not extent > 0.0:
        raise InvalidSkeleton("all joints are at the same point; a skeleton needs distinct joint positions")
    q = centred / extent  # scale-free copy: norms cannot overflow or underflow
    _check_outliers(q)
    size = float(np.max(np.linalg.norm(q, axis=1)))
    gaps = np.linalg.norm(q[_PAIR_A] - q[_PAIR_B], axis=1)
    close = np.flatnonzero(gaps < COINCIDENT_FRACTION * size)
    if len(close):
        k = close[0]
        a, b = HumanJoint(_PAIR_A[k]), HumanJoint(_PAIR_B[k])
        scale = extent * float(np.max(np.abs(p)))
        raise InvalidSkeleton(
            f"joints {a.key} and {b.key} coincide (distance {gaps[k] * scale:.3g} vs skeleton size "
            f"{size * scale:.3g}); they must be apart"
        )


def _check_outliers(q: np.ndarray) -> None:
    """Raise ``InvalidSkeleton`` naming the joints of the scale-free ``q`` that lie far outside the body."""
    r = np.linalg.norm(q - np.median(q, axis=0), axis=1)
    typical = float(np.median(r))
    outside = np.flatnonzero(r > OUTLIER_RATIO * typical)
    if typical > 0.0 and len(outside):
        names = ", ".join(JOINT_NAMES[i] for i in outside)
        raise InvalidSkeleton(
            f"joint(s) {names} lie far outside the body: {float(np.max(r)) / typical:.3g} times the typical "
            f"joint's distance from the joints' median (at most {OUTLIER_RATIO:g}); check their coordinates"
        )


def parse_skeleton_json(obj: Any, where: str = "skeleton") -> Skeleton:
    """The skeleton (metres) of a decoded JSON object; every problem becomes an ``InvalidSkeleton``."""
    if not isinstance(obj, Mapping):
        raise InvalidSkeleton(
            f'{where}: expected a JSON object {{"joints": {{name: [x, y, z]}}, "units": "m"}}, got {type(obj).__name__}'
        )
    unknown_keys = set(obj) - {"joints", "units"}
    if "joints" not in obj:
        raise InvalidSkeleton(f'{where}: missing "joints" (an object mapping the 15 joint names to [x, y, z])')
    units = obj.get("units", "m")
    if not isinstance(units, str) or units not in UNIT_TO_M:
        raise InvalidSkeleton(f'{where}: "units" is {units!r}; valid units are {sorted(UNIT_TO_M)}')
    joints = obj["joints"]
    if not isinstance(joints, Mapping):
        raise InvalidSkeleton(f'{where}: "joints" must be an object {{name: [x, y, z]}}, got {type(joints).__name__}')
    missing = [n for n in JOINT_NAMES if n not in joints]
    extra = sorted(set(joints) - set(JOINT_NAMES))
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"missing joint(s) {', '.join(missing)}")
        if extra:
            parts.append(f"unknown joint(s) {', '.join(map(str, extra))}")
        raise InvalidSkeleton(f"{where}: {'; '.join(parts)}; the 15 joints are {', '.join(JOINT_NAMES)}")
    rows = []
    for name in JOINT_NAMES:
        v = joints[name]
        if (
            not isinstance(v, list | tuple)
            or len(v) != 3
            or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in v)
        ):
            raise InvalidSkeleton(f"{where}: joint {name} must be a list of 3 numbers [x, y, z], got {v!r}")
        try:
            finite = all(math.isfinite(float(c)) for c in v)
        except OverflowError:  # an integer literal too large for a float
            finite = False
        if not finite:
            raise InvalidSkeleton(
                f"{where}: joint {name} has a non-finite coordinate (NaN, inf or too large) "
                f"{str(v)[:80]}; coordinates must be finite numbers"
            )
        rows.append(v)
    del unknown_keys  # other top-level keys (e.g. "confidence" from `estimate`) are allowed and ignored
    hands = parse_hands_json(obj["hands"], where) if "hands" in obj else {}
    scale = UNIT_TO_M[units]
    try:
        return Skeleton(np.asarray(rows, dtype=float) * scale, {side: h * scale for side, h in hands.items()})
    except InvalidSkeleton as exc:
        raise InvalidSkeleton(f"{where}: {exc}") from None


@dataclass(frozen=True)
class SkeletonRecord:
    """One document of a skeleton file: its ``where`` label (``path`` for a whole-file JSON document,
    ``path:line`` for a JSON-lines line) and either its ``skeleton`` or its ``error``. ``line`` is the line
    number of a JSON-lines line, None when the record stands for the whole file."""

    where: str
    line: int | None
    skeleton: Skeleton | None = None
    error: InvalidSkeleton | None = None


#: A JSON-lines line longer than this is reported as bad without being decoded (one skeleton is ~1 KB).
MAX_LINE_BYTES = 1 << 20
#: A whole-file (pretty-printed) JSON document larger than this is refused.
MAX_DOCUMENT_BYTES = 64 << 20


def iter_skeleton_file(path: str | Path) -> Iterator[SkeletonRecord]:
    """Stream the skeletons of a JSON file or a JSON-lines file (one object per line), one record at a time.

    A JSON-lines file is read line by line in constant memory; every line yields a :class:`SkeletonRecord`
    holding its skeleton or its ``InvalidSkeleton`` (line number and reason), so a caller can report a bad
    line and go on. A file whose first line is not a JSON document on its own is read whole as one
    (pretty-printed) JSON document; a one-line file counts as a whole-file document too. Problems with the
    file itself (missing, unreadable, empty) raise ``InvalidSkeleton`` at once.
    """
    path = Path(path)
    try:
        f = path.open("rb")
    except FileNotFoundError:
        raise InvalidSkeleton(f"skeleton file {path} does not exist") from None
    except OSError as exc:
        raise InvalidSkeleton(f"cannot read skeleton file {path}: {exc.strerror or exc}") from None
    with f:
        lines = _numbered_lines(f, path)
        first = next(lines, None)
        if first is None:
            raise InvalidSkeleton(f"skeleton file {path} is empty; expected a JSON object or JSON lines")
        obj, problem = _decode_line(path, *first)
        if problem is not None:  # maybe one (pretty-printed) document over several lines
            f.seek(0)
            yield _whole_document(path, f.read(MAX_DOCUMENT_BYTES + 1), problem)
            return
        second = next(lines, None)
        if second is None:  # one line: the file is one document, labelled by the path alone
            yield _record(f"{path}", None, obj, problem)
            return
        yield _record(f"{path}:{first[0]}", first[0], obj, problem)
        for lineno, raw in itertools.chain([second], lines):
            yield _record(f"{path}:{lineno}", lineno, *_decode_line(path, lineno, raw))


def read_skeleton_file(path: str | Path) -> Iterator[tuple[str, Skeleton]]:
    """Yield ``(label, skeleton)`` for each skeleton in a JSON file or a JSON-lines file (one object per line).

    The whole file is validated before anything is yielded (the first bad document raises its
    ``InvalidSkeleton``), so a bad line never leaves partial output; :func:`iter_skeleton_file` streams.
    """
    good = []
    for record in iter_skeleton_file(path):
        if record.error is not None:
            raise record.error
        assert record.skeleton is not None
        good.append((record.where, record.skeleton))
    yield from good


def _numbered_lines(f: Any, path: Path) -> Iterator[tuple[int, bytes | None]]:
    """(line number, bytes) of the non-blank lines of the binary file ``f``; bytes None for an over-long line
    (its rest is skipped, so memory stays bounded)."""
    lineno = 0
    while True:
        try:
            raw = f.readline(MAX_LINE_BYTES + 1)
        except OSError as exc:  # e.g. a folder: EISDIR on the first read
            raise InvalidSkeleton(f"cannot read skeleton file {path}: {exc.strerror or exc}") from None
        if not raw:
            return
        lineno += 1
        if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
            while (rest := f.readline(MAX_LINE_BYTES)) and not rest.endswith(b"\n"):
                pass
            yield lineno, None
        elif raw.strip():
            yield lineno, raw


def _decode_line(path: Path, lineno: int, raw: bytes | None) -> tuple[Any, str | None]:
    """(decoded JSON, None) or (None, the reason the line is not one JSON document)."""
    if raw is None:
        return None, f"longer than {MAX_LINE_BYTES >> 20} MiB; expected one skeleton object per line"
    try:
        return json.loads(raw.decode("utf-8")), None
    except UnicodeDecodeError as exc:
        return None, f"not UTF-8 text ({exc.reason} at byte {exc.start}); expected one skeleton object per line"
    except RecursionError:
        return None, "JSON nested too deeply; expected a skeleton object"
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON ({exc.msg} at column {exc.colno}); expected one skeleton object per line"


def _whole_document(path: Path, data: bytes, first_line_problem: str) -> SkeletonRecord:
    """The record of a file read whole as one JSON document (its first line alone was not one)."""
    if len(data) > MAX_DOCUMENT_BYTES:
        problem = f"larger than {MAX_DOCUMENT_BYTES >> 20} MiB and not JSON lines (line 1: {first_line_problem})"
        return _record(f"{path}", None, None, problem)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return _record(f"{path}", None, None, f"cannot read skeleton file {path} as UTF-8 text: {exc}", bare=True)
    try:
        return _record(f"{path}", None, json.loads(text), None)
    except RecursionError:
        return _record(f"{path}", None, None, "JSON nested too deeply; expected a skeleton object")
    except json.JSONDecodeError:  # neither one document nor JSON lines: report line 1 as JSON lines would
        return _record(f"{path}:1", None, None, first_line_problem)


def _record(where: str, line: int | None, obj: Any, problem: str | None, bare: bool = False) -> SkeletonRecord:
    if problem is not None:
        return SkeletonRecord(where, line, error=InvalidSkeleton(problem if bare else f"{where}: {problem}"))
    try:
        return SkeletonRecord(where, line, skeleton=parse_skeleton_json(obj, where))
    except InvalidSkeleton as exc:
        return SkeletonRecord(where, line, error=exc)
