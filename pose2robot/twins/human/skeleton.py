"""The 15-joint skeleton as a typed value: validation, mirroring and JSON I/O.

A skeleton is a (15, 3) array of joint positions in ``HumanJoint`` order, in any rigid frame and at any
uniform scale (the twin keeps its own segment lengths). It is validated once, where it enters (JSON, an
estimator's result, a caller's array: :meth:`Skeleton.of`), and travels inward as a :class:`Skeleton`, so
the stages behind that boundary never check it again. JSON form::

    {"joints": {"pelvis": [x, y, z], "neck": [...], ...15 names...}, "units": "m"}

``units`` is one of :data:`UNIT_TO_M` (default ``m``); positions are converted to metres.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.joints import JOINT_NAMES, MIRROR_INDEX, PARENT, HumanJoint

#: Length units a skeleton (JSON ``units``, a BVH file's unit guess in ``sequences.mocap``) may be in.
UNIT_TO_M: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
#: Two joints closer than this fraction of the skeleton's size count as coincident.
COINCIDENT_FRACTION = 1e-3
_CHILDREN = np.array([j for j, parent in PARENT.items() if parent is not None])
_PARENTS = np.array([parent for parent in PARENT.values() if parent is not None])
#: Reflection x -> -x of a skeleton's own frame (with the left/right swap, ``mirror_skeleton``).
_REFLECT_X = np.array([-1.0, 1.0, 1.0])


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint positions ``p_m`` (15, 3, read-only), metres, ``HumanJoint`` order, frame given by the producer.

    Constructing one validates it (``InvalidSkeleton`` otherwise, see :func:`validate_positions`); it is
    array-like (``np.asarray(skeleton)`` is ``p_m``) so numpy code reads it directly.
    """

    p_m: np.ndarray

    def __post_init__(self) -> None:
        p = np.array(self.p_m, dtype=float)
        validate_positions(p)
        p.setflags(write=False)
        object.__setattr__(self, "p_m", p)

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
        """The mirror image (:func:`mirror_skeleton`)."""
        return Skeleton(mirror_skeleton(self.p_m))

    def to_json(self) -> dict[str, Any]:
        return {"joints": {name: [float(v) for v in self.p_m[i]] for i, name in enumerate(JOINT_NAMES)}, "units": "m"}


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

    Degenerate: all joints at one point, a segment of (near) zero length, or coincident left/right hips or
    shoulders (the torso frames need them), each judged relative to the skeleton's size so that any
    uniform scale of a valid skeleton is valid.
    """
    if p.shape != (len(JOINT_NAMES), 3):
        raise InvalidSkeleton(f"a skeleton has {len(JOINT_NAMES)} joints with 3 coordinates each, got shape {p.shape}")
    bad = [JOINT_NAMES[i] for i in range(len(p)) if not np.all(np.isfinite(p[i]))]
    if bad:
        raise InvalidSkeleton(f"non-finite coordinates (NaN or inf) at joint(s) {', '.join(bad)}")
    centred = p - p.mean(axis=0)
    extent = float(np.max(np.abs(centred)))
    if not extent > 0.0:
        raise InvalidSkeleton("all joints are at the same point; a skeleton needs distinct joint positions")
    q = centred / extent  # scale-free copy: norms cannot overflow or underflow
    size = float(np.max(np.linalg.norm(q, axis=1)))
    gaps = np.linalg.norm(q[_PAIR_A] - q[_PAIR_B], axis=1)
    close = np.flatnonzero(gaps < COINCIDENT_FRACTION * size)
    if len(close):
        k = close[0]
        a, b = HumanJoint(_PAIR_A[k]), HumanJoint(_PAIR_B[k])
        raise InvalidSkeleton(
            f"joints {a.key} and {b.key} coincide (distance {gaps[k] * extent:.3g} vs skeleton size "
            f"{size * extent:.3g}); they must be apart"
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
    try:
        return Skeleton(np.asarray(rows, dtype=float) * UNIT_TO_M[units])
    except InvalidSkeleton as exc:
        raise InvalidSkeleton(f"{where}: {exc}") from None


def read_skeleton_file(path: str | Path) -> Iterator[tuple[str, Skeleton]]:
    """Yield ``(label, skeleton)`` for each skeleton in a JSON file or a JSON-lines file (one object per line).

    The whole file is validated before anything is yielded, so a bad line never leaves partial output.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InvalidSkeleton(f"skeleton file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidSkeleton(f"cannot read skeleton file {path} as UTF-8 text: {exc}") from None
    if not text.strip():
        raise InvalidSkeleton(f"skeleton file {path} is empty; expected a JSON object or JSON lines")
    try:
        docs = [(f"{path}", json.loads(text))]
    except RecursionError:
        raise InvalidSkeleton(f"{path}: JSON nested too deeply; expected a skeleton object") from None
    except json.JSONDecodeError:
        docs = []
        for lineno, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                docs.append((f"{path}:{lineno}", json.loads(line)))
            except RecursionError:
                raise InvalidSkeleton(f"{path}:{lineno}: JSON nested too deeply; expected a skeleton object") from None
            except json.JSONDecodeError as exc:
                raise InvalidSkeleton(
                    f"{path}:{lineno}: not valid JSON ({exc.msg} at column {exc.colno}); "
                    "expected one skeleton object per line"
                ) from None
    parsed = [(where, parse_skeleton_json(obj, where)) for where, obj in docs]
    yield from parsed
