"""Optional hand points of a skeleton and the hand orientation frame built from them. Pure numpy.

A skeleton may carry, per side, three hand points in the same frame and units as its joints (JSON, in the
skeleton document beside ``"joints"``; either side may be absent)::

    "hands": {"left": {"index": [x, y, z], "pinky": [x, y, z], "thumb": [x, y, z]}, "right": {...}}

``index``, ``pinky`` and ``thumb`` are BlazePose's hand landmarks (17-22: a point on the index finger, on
the little finger and on the thumb; each away from the wrist joint). From them and the wrist joint the
**hand frame** (:func:`hand_frame`, columns x, y, z in the skeleton's frame, right-handed) is::

    x = unit(mid(index, pinky) - wrist)                    the hand direction (wrist -> knuckles)
    l = the thumb side, orthogonal to x: (index - pinky) orthogonalised against x; where index and pinky
        are (near) in line with the wrist (that part below HAND_LATERAL_MIN of the hand length), the
        thumb (thumb - wrist, orthogonalised) decides instead
    z = the palm normal (out of the palm): l × x for the right hand, x × l for the left
    y = z × x                                             (pinky side for the right hand, thumb side for the left)

so that with arms hanging and palms forward (anatomical position) both hands have x down, z forward, and
the mirror image of a left hand frame is the right hand frame with y negated (``M H diag(1, -1, 1)``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pose2robot.errors import InvalidSkeleton
from pose2robot.twins.human.joints import ARM_JOINTS, SIDES

#: The hand points of one side, in the order of the (3, 3) arrays.
HAND_POINTS: tuple[str, str, str] = ("index", "pinky", "thumb")
#: A hand point closer to the wrist than this fraction of the skeleton's size coincides with it.
HAND_COINCIDENT_FRACTION = 1e-3
#: A hand point farther from the wrist than this fraction of the skeleton's size is not on the hand
#: (a hand is ~0.1 of the stature; the skeleton size is the largest joint distance from the joints' mean,
#: ~0.5 of the stature standing).
HAND_MAX_FRACTION = 0.5
#: The thumb-side component (index - pinky or thumb - wrist, orthogonal to the hand direction) must reach
#: this fraction of the hand length; below it the palm's plane is undefined.
HAND_LATERAL_MIN = 0.1
_OTHER_SIDE = {"left": "right", "right": "left"}
_REFLECT_X = np.array([-1.0, 1.0, 1.0])


def _lateral(x: np.ndarray, index: np.ndarray, pinky: np.ndarray, thumb: np.ndarray, scale: float) -> np.ndarray | None:
    """The thumb-side direction (unit, orthogonal to ``x``) or None when neither cue defines it."""
    for v in (index - pinky, thumb):
        perp = v - (v @ x) * x
        n = float(np.linalg.norm(perp))
        if n >= HAND_LATERAL_MIN * scale:
            out: np.ndarray = perp / n
            return out
    return None


def hand_frame(side: str, wrist: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(3, 3) hand frame (columns x, y, z; module docstring) of the wrist (3,) and hand points (3, 3:
    index, pinky, thumb) of ``side``. Raises ``InvalidSkeleton`` when the frame is undefined."""
    index, pinky, thumb = (np.asarray(points[k], dtype=float) - wrist for k in range(3))
    mid = 0.5 * (index + pinky)
    length = float(np.linalg.norm(mid))
    scale = max(float(np.linalg.norm(index)), float(np.linalg.norm(pinky)))
    if not length > HAND_LATERAL_MIN * scale:
        raise InvalidSkeleton(
            f"{side} hand: the middle of index and pinky lies at the wrist; the hand direction is undefined"
        )
    x = mid / length
    lat = _lateral(x, index, pinky, thumb, length)
    if lat is None:
        raise InvalidSkeleton(
            f"{side} hand: index, pinky and thumb are in line with the wrist; the palm's plane is undefined "
            f"(index - pinky or thumb must reach {HAND_LATERAL_MIN:g} of the hand length sideways)"
        )
    z = np.cross(lat, x) if side == "right" else np.cross(x, lat)
    return np.stack([x, np.cross(z, x), z], axis=1)


def validate_hands(p: np.ndarray, hands: Mapping[str, np.ndarray], size: float) -> dict[str, np.ndarray]:
    """Read-only (3, 3) copies of ``hands`` (side -> index, pinky, thumb) of the (15, 3) skeleton ``p``
    whose size (largest joint distance from the joints' mean) is ``size``; ``InvalidSkeleton`` naming the
    problem otherwise (unknown side, shape, non-finite, a point at the wrist or far off, no hand frame)."""
    out: dict[str, np.ndarray] = {}
    for side, value in hands.items():
        if side not in SIDES:
            raise InvalidSkeleton(f"hands: unknown side {side!r}; the sides are {', '.join(SIDES)}")
        h = np.array(value, dtype=float)
        if h.shape != (3, 3):
            raise InvalidSkeleton(f"{side} hand: expected 3 points ({', '.join(HAND_POINTS)}) x 3, got {h.shape}")
        if not np.all(np.isfinite(h)):
            raise InvalidSkeleton(f"{side} hand: non-finite coordinates (NaN or inf)")
        wrist = p[ARM_JOINTS[side][2]]
        dist = np.linalg.norm(h - wrist, axis=1)
        for name, d in zip(HAND_POINTS, dist, strict=True):
            if not d > HAND_COINCIDENT_FRACTION * size:
                raise InvalidSkeleton(f"{side} hand: {name} coincides with the {side} wrist (distance {d:.3g})")
            if d > HAND_MAX_FRACTION * size:
                raise InvalidSkeleton(
                    f"{side} hand: {name} lies {d:.3g} from the {side} wrist, more than {HAND_MAX_FRACTION:g} of "
                    f"the skeleton's size ({size:.3g}); hand points are in the joints' frame and units"
                )
        hand_frame(side, wrist, h)
        h.setflags(write=False)
        out[side] = h
    return out


def mirror_hands(hands: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The hands of the mirrored skeleton (``skeleton.mirror_skeleton``: x -> -x, left <-> right)."""
    return {_OTHER_SIDE[side]: np.asarray(h) * _REFLECT_X for side, h in hands.items()}


def parse_hands_json(obj: Any, where: str) -> dict[str, np.ndarray]:
    """``{side: (3, 3)}`` (unscaled) of a skeleton document's ``"hands"`` value; ``InvalidSkeleton`` otherwise."""
    form = '{"left": {"index": [x, y, z], "pinky": [x, y, z], "thumb": [x, y, z]}, "right": {...}}'
    if not isinstance(obj, Mapping):
        raise InvalidSkeleton(f'{where}: "hands" must be an object {form}, got {type(obj).__name__}')
    out: dict[str, np.ndarray] = {}
    for side, points in obj.items():
        if side not in SIDES:
            raise InvalidSkeleton(f'{where}: "hands" has unknown side {side!r}; valid sides are {", ".join(SIDES)}')
        if not isinstance(points, Mapping):
            raise InvalidSkeleton(
                f'{where}: hands.{side} must be an object {{"index": [x, y, z], "pinky": [...], "thumb": [...]}}, '
                f"got {type(points).__name__}"
            )
        missing = [n for n in HAND_POINTS if n not in points]
        extra = sorted(set(points) - set(HAND_POINTS))
        if missing or extra:
            what = "; ".join(
                ([f"missing {', '.join(missing)}"] if missing else [])
                + ([f"unknown {', '.join(extra)}"] if extra else [])
            )
            raise InvalidSkeleton(f"{where}: hands.{side}: {what}; a hand has the points {', '.join(HAND_POINTS)}")
        rows = []
        for name in HAND_POINTS:
            v = points[name]
            if (
                not isinstance(v, list | tuple)
                or len(v) != 3
                or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in v)
            ):
                raise InvalidSkeleton(
                    f"{where}: hands.{side}.{name} must be a list of 3 numbers [x, y, z], got {v!r:.80}"
                )
            try:
                row = [float(c) for c in v]
            except OverflowError:
                row = [float("inf")]
            if not all(np.isfinite(row)):
                raise InvalidSkeleton(f"{where}: hands.{side}.{name} has a non-finite coordinate {str(v)[:80]}")
            rows.append(row)
        out[side] = np.array(rows)
    return out


def hands_to_json(hands: Mapping[str, np.ndarray]) -> dict[str, dict[str, list[float]]]:
    return {side: {n: [float(c) for c in h[k]] for k, n in enumerate(HAND_POINTS)} for side, h in hands.items()}
