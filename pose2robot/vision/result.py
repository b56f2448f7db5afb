"""The vision stage's output: one person's 3D skeleton (body frame) and 2D keypoints, and its JSON form.

The JSON is the skeleton format of :mod:`pose2robot.twins.human.skeleton` (``pose2robot map --skeleton``
reads it unchanged; the extra keys are ignored there)::

    {"joints": {name: [x, y, z]}, "units": "m", "keypoints_2d": {name: [u, v]},
     "confidence": {name: c}, "person_score": p, "backend": "ours",
     "hands": {side: {"index": [x, y, z], "pinky": [...], "thumb": [...]}},   (only hands seen; BlazePose)
     "candidates": [{"score": s, "box_px": [x0, y0, x1, y1], "chosen": true}, ...]}
                                       (only from an estimator that detects people; BlazePose's detector)

``candidates``: every person the estimator's detector found (best score first), the one whose skeleton this
is marked ``chosen``; ``box_px`` is the detection's body square (centre the hips, half side the body radius)
in input-image pixels. The verdict's ``ambiguous_person`` rule reads them (``pose2robot/verdict.py``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pose2robot.twins.human.hands import hands_to_json
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.skeleton import Skeleton


@dataclass(frozen=True)
class Candidate:
    """One person the detector found: ``score`` in [0, 1], ``box_px`` its body square (x0, y0, x1, y1) in
    input-image pixels, ``chosen``: the one whose skeleton the estimate is."""

    score: float
    box_px: tuple[float, float, float, float]
    chosen: bool = False

    def __post_init__(self) -> None:
        box = tuple(float(v) for v in self.box_px)
        if not 0.0 <= float(self.score) <= 1.0 or len(box) != 4 or not all(np.isfinite(box)):
            raise ValueError(f"Candidate needs a score in [0, 1] and 4 finite box values, got {self.score}, {box}")
        object.__setattr__(self, "score", float(self.score))
        object.__setattr__(self, "box_px", box)

    def to_json(self) -> dict[str, Any]:
        return {"score": round(self.score, 4), "box_px": [round(v, 2) for v in self.box_px], "chosen": self.chosen}

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> Candidate:
        try:
            return cls(float(doc["score"]), tuple(float(v) for v in doc["box_px"]), bool(doc.get("chosen", False)))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"a candidate must be {{'score': s, 'box_px': [x0, y0, x1, y1], 'chosen': bool}}, "
                             f"got {doc!r} ({exc})") from None  # fmt: skip


def candidates_from_json(doc: Mapping[str, Any]) -> tuple[Candidate, ...]:
    """The ``candidates`` of an estimate's JSON (``()`` when it has none: the key is optional)."""
    return tuple(Candidate.from_json(c) for c in doc.get("candidates", ()))


@dataclass(frozen=True, eq=False)
class PoseEstimate:
    """``joints_body_m`` (15, 3): body frame (origin pelvis, x forward, y left, z up), nominal-stature m.
    ``keypoints_2d_px`` (15, 2): (u, v) in input-image pixels. ``confidence`` (15,) in [0, 1].
    ``person_score`` in [0, 1]. ``joints_camera_m`` (15, 3): the same joints root-relative in camera axes.
    ``hands_body_m``: optional hand points (side -> (3, 3) index, pinky, thumb; body frame, m) of the hands
    seen. ``candidates``: the people the estimator's detector found (:class:`Candidate`, one ``chosen``;
    empty where the estimator has no detector or it found nobody). ``skeleton``: ``joints_body_m`` (and
    the hands) as the validated :class:`Skeleton` the later stages take."""

    joints_body_m: np.ndarray
    keypoints_2d_px: np.ndarray
    confidence: np.ndarray
    person_score: float
    joints_camera_m: np.ndarray
    backend: str = "ours"
    hands_body_m: Mapping[str, np.ndarray] = field(default_factory=dict)
    candidates: tuple[Candidate, ...] = ()
    skeleton: Skeleton = field(init=False, repr=False)

    def __post_init__(self) -> None:
        shapes = {"joints_body_m": (15, 3), "keypoints_2d_px": (15, 2), "confidence": (15,),
                  "joints_camera_m": (15, 3)}  # fmt: skip
        for name, shape in shapes.items():
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"PoseEstimate.{name} must be finite with shape {shape}, got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "candidates", tuple(self.candidates))
        if self.candidates and sum(c.chosen for c in self.candidates) != 1:
            raise ValueError("PoseEstimate.candidates must mark exactly one candidate chosen")
        object.__setattr__(self, "skeleton", Skeleton(self.joints_body_m, self.hands_body_m))

    def to_json(self) -> dict[str, Any]:
        def named(a: np.ndarray) -> dict[str, Any]:
            return {n: [round(float(v), 5) for v in a[i]] for i, n in enumerate(JOINT_NAMES)}

        return {
            "joints": named(self.joints_body_m),
            "units": "m",
            "keypoints_2d": named(self.keypoints_2d_px),
            "confidence": {n: round(float(self.confidence[i]), 4) for i, n in enumerate(JOINT_NAMES)},
            "person_score": round(float(self.person_score), 4),
            "backend": self.backend,
            **({"hands": _rounded(hands_to_json(self.skeleton.hands_m))} if self.hands_body_m else {}),
            **({"candidates": [c.to_json() for c in self.candidates]} if self.candidates else {}),
        }


def _rounded(hands: dict[str, dict[str, list[float]]]) -> dict[str, dict[str, list[float]]]:
    return {side: {n: [round(v, 5) for v in xyz] for n, xyz in pts.items()} for side, pts in hands.items()}
