"""The vision stage's output: one person's 3D skeleton (body frame) and 2D keypoints, and its JSON form.

The JSON is the skeleton format of :mod:`pose2robot.twins.human.skeleton` (``pose2robot map --skeleton``
reads it unchanged; the extra keys are ignored there)::

    {"joints": {name: [x, y, z]}, "units": "m", "keypoints_2d": {name: [u, v]},
     "confidence": {name: c}, "person_score": p, "backend": "ours",
     "hands": {side: {"index": [x, y, z], "pinky": [...], "thumb": [...]}}}   (only hands seen; BlazePose)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pose2robot.twins.human.hands import hands_to_json
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class PoseEstimate:
    """``joints_body_m`` (15, 3): body frame (origin pelvis, x forward, y left, z up), nominal-stature m.
    ``keypoints_2d_px`` (15, 2): (u, v) in input-image pixels. ``confidence`` (15,) in [0, 1].
    ``person_score`` in [0, 1]. ``joints_camera_m`` (15, 3): the same joints root-relative in camera axes.
    ``hands_body_m``: optional hand points (side -> (3, 3) index, pinky, thumb; body frame, m) of the hands
    seen. ``skeleton``: ``joints_body_m`` (and the hands) as the validated :class:`Skeleton` the later
    stages take."""

    joints_body_m: np.ndarray
    keypoints_2d_px: np.ndarray
    confidence: np.ndarray
    person_score: float
    joints_camera_m: np.ndarray
    backend: str = "ours"
    hands_body_m: Mapping[str, np.ndarray] = field(default_factory=dict)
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
        }


def _rounded(hands: dict[str, dict[str, list[float]]]) -> dict[str, dict[str, list[float]]]:
    return {side: {n: [round(v, 5) for v in xyz] for n, xyz in pts.items()} for side, pts in hands.items()}
