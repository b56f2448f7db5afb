"""Accuracy type I and type II (paper 001, §4, Eqs. 20–22), plus unambiguous figures beside them.

The paper leaves units and normalisation open; pose2robot fixes them as follows (docs/accuracy.md):

1. Each arm (shoulder, elbow, wrist) is brought to one canonical arm: shoulder at the origin, upper
   arm and forearm keep their directions and get the canonical lengths — the human twin's proportions
   (upper arm 0.186 H, forearm 0.146 H, Drillis & Contini) scaled to ``arm_length_cm`` in total (default
   60 cm, about an adult arm: 0.332 × 1.75 m = 58 cm). Scaling each *segment*, not just the whole arm,
   is what makes the paper's statement hold that type II "theoretically has to be 100 %": a YuMi arm
   (upper arm : forearm ≈ 0.49 : 0.51) and a human arm (0.56 : 0.44) in the same pose would otherwise
   differ by up to 4 cm per sample point at a right-angled elbow, and no robot pose could score above
   ~76 % on it. The figure therefore measures pose similarity, independent of link proportions.
   Both arms must be expressed in corresponding frames (a person's chest frame, the robot's
   ``yumi_body``; see ``retarget.py``).
2. The 7 sample points ``P_i = C(i/6)`` of each arm's 6th-degree Bezier curve (``bezier.py``) are
   compared point by point::

       E = (1/d) · Σ_{i=0..6} |P_i − P'_i|_cm · 100 %,   d = 30 (the paper's constant)        (20)
       accuracy = 100 − (E_left + E_right) / 2                                                    (21, 22)

   Type I compares a ground-truth skeleton with the twin corrected from an estimated one; type II the
   human twin with the robot. E is not clipped: an accuracy below 0 means a very different pose.
3. Beside it: the mean sample-point distance in millimetres (same normalised arms), and the angle
   between corresponding upper arms and forearms in degrees.
4. Where the person's hand frame is known (``twins/human/hands.py``): the angle between the person's hand
   direction and the robot's (flange approach axis), and between the palm normal and the robot's
   corresponding flange axis, in degrees. They stand beside E, not in it: Eq. 20's curve runs from the
   shoulder to the wrist, so the hand is not part of the paper's type II (docs/mapping.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pose2robot.mapping.bezier import SPLIT_BERNSTEIN, equidistant_control_points
from pose2robot.twins.human.joints import SIDES
from pose2robot.vecmath import clip1, norm3

DEFAULT_D = 30.0
DEFAULT_ARM_LENGTH_CM = 60.0
#: Canonical split of the arm length (Drillis & Contini: upper arm 0.186 H, forearm 0.146 H).
UPPER_ARM_FRACTION = 0.186 / (0.186 + 0.146)


@dataclass(frozen=True)
class ArmAccuracy:
    error_pct: float  # E of Eq. 20
    mean_position_error_mm: float  # mean |P_i - P'_i| over the 7 sample points, normalised arms
    upper_arm_direction_error_deg: float
    forearm_direction_error_deg: float
    hand_direction_error_deg: float | None = None  # None: the person's hand was not seen
    palm_normal_error_deg: float | None = None

    @property
    def accuracy_pct(self) -> float:
        return 100.0 - self.error_pct


@dataclass(frozen=True)
class Accuracy:
    """Per-arm results and the combined figure of Eq. 21/22."""

    left: ArmAccuracy
    right: ArmAccuracy

    @property
    def mean_pct(self) -> float:
        return 100.0 - (self.left.error_pct + self.right.error_pct) / 2.0

    def to_json(self) -> dict[str, Any]:
        arms = {"left": self.left, "right": self.right}
        return {
            "left": self.left.accuracy_pct,
            "right": self.right.accuracy_pct,
            "mean": self.mean_pct,
            "mean_position_error_mm": {s: a.mean_position_error_mm for s, a in arms.items()},
            "direction_error_deg": {
                s: {"upper_arm": a.upper_arm_direction_error_deg, "forearm": a.forearm_direction_error_deg}
                for s, a in arms.items()
            },
            **self._hands_json(),
        }

    def _hands_json(self) -> dict[str, Any]:
        arms = {"left": self.left, "right": self.right}
        seen = {s: a for s, a in arms.items() if a.hand_direction_error_deg is not None}
        if not seen:
            return {}
        return {
            "hand_direction_error_deg": {s: a.hand_direction_error_deg for s, a in seen.items()},
            "palm_normal_error_deg": {s: a.palm_normal_error_deg for s, a in seen.items()},
        }


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b / (norm3(a) * norm3(b)))
    return float(np.degrees(np.arccos(clip1(float(c)))))


def canonical_arm(arm: np.ndarray, arm_length_cm: float = DEFAULT_ARM_LENGTH_CM) -> np.ndarray:
    """(3, 3) canonical arm (cm): shoulder at 0, segment directions of ``arm``, canonical lengths."""
    arm = np.asarray(arm, dtype=float)
    u = arm[1] - arm[0]
    f = arm[2] - arm[1]
    elbow = u * (arm_length_cm * UPPER_ARM_FRACTION / norm3(u))
    wrist = elbow + f * (arm_length_cm * (1.0 - UPPER_ARM_FRACTION) / norm3(f))
    return np.stack([np.zeros(3), elbow, wrist])


def _canonical_sample_weights() -> np.ndarray:
    """(7, 3) weights W with samples = W @ canonical_arm: the canonical arm's lengths are fixed, so its
    equidistant control points, and hence its Bezier samples, are fixed combinations of its 3 joints."""
    # control points of the polyline with shoulder/elbow/wrist = basis vectors, at canonical lengths
    f = UPPER_ARM_FRACTION
    polyline = np.array([[0.0, 0.0, 0.0], [f, 0.0, 0.0], [f, 1.0 - f, 0.0]])
    cp = equidistant_control_points(polyline)
    # each control point lies on one segment: express it as a combination of that segment's end joints
    weights = np.zeros((len(cp), 3))
    for i, c in enumerate(cp):
        if c[1] <= 0.0:  # on the upper arm: c = (1 - t) S + t E
            t = c[0] / UPPER_ARM_FRACTION
            weights[i] = (1.0 - t, t, 0.0)
        else:  # on the forearm: c = (1 - t) E + t W
            t = c[1] / (1.0 - UPPER_ARM_FRACTION)
            weights[i] = (0.0, 1.0 - t, t)
    return SPLIT_BERNSTEIN @ weights


_SAMPLE_WEIGHTS = _canonical_sample_weights()


def normalised_samples(arm: np.ndarray, arm_length_cm: float = DEFAULT_ARM_LENGTH_CM) -> np.ndarray:
    """(7, 3) Bezier sample points (cm) of an arm (3, 3) brought to the canonical arm (Eq. 19)."""
    samples: np.ndarray = _SAMPLE_WEIGHTS @ canonical_arm(arm, arm_length_cm)
    return samples


def arm_accuracy(
    reference: np.ndarray, other: np.ndarray, d: float = DEFAULT_D, arm_length_cm: float = DEFAULT_ARM_LENGTH_CM
) -> ArmAccuracy:
    """Compare two arms (3, 3): shoulder, elbow, wrist each, in corresponding frames."""
    p_ref = normalised_samples(reference, arm_length_cm)
    p_other = normalised_samples(other, arm_length_cm)
    dist_cm = np.linalg.norm(p_ref - p_other, axis=1)
    return ArmAccuracy(
        error_pct=float(dist_cm.sum() / d * 100.0),
        mean_position_error_mm=float(dist_cm.mean() * 10.0),
        upper_arm_direction_error_deg=_angle_deg(reference[1] - reference[0], other[1] - other[0]),
        forearm_direction_error_deg=_angle_deg(reference[2] - reference[1], other[2] - other[1]),
    )


def accuracy(
    reference_arms: dict[str, np.ndarray],
    other_arms: dict[str, np.ndarray],
    d: float = DEFAULT_D,
    arm_length_cm: float = DEFAULT_ARM_LENGTH_CM,
    hands: dict[str, np.ndarray] | None = None,
    other_hands: dict[str, np.ndarray] | None = None,
) -> Accuracy:
    """Accuracy of ``other_arms`` against ``reference_arms`` (dicts side -> (3, 3)); with hand frames
    (side -> (3, 3), columns direction, y, palm normal, in the arms' frames) on the sides both have, the
    hand-direction and palm-normal errors too."""
    out = []
    for s in SIDES:
        arm = arm_accuracy(reference_arms[s], other_arms[s], d, arm_length_cm)
        if hands and other_hands and s in hands and s in other_hands:
            h, o = hands[s], other_hands[s]
            arm = replace(arm, hand_direction_error_deg=_angle_deg(h[:, 0], o[:, 0]),
                          palm_normal_error_deg=_angle_deg(h[:, 2], o[:, 2]))  # fmt: skip
        out.append(arm)
    return Accuracy(*out)
