"""Range of motion of the human twin, as swing-twist limits per segment rotation.

Each non-root local rotation ``R_local[j]`` (the segment ending at ``j``, see ``model.py``) is split into
a *twist* about the segment's rest direction and a *swing* that moves the segment away from its rest
direction. The swing is limited by an elliptical cone: its half-angle is interpolated between the four
limits towards ``+axis_a, -axis_a, +axis_b, -axis_b``; the twist by an interval.

Values (degrees) are the "average normal" active ranges of the American Academy of Orthopaedic Surgeons,
*Joint Motion: Method of Measuring and Recording* (AAOS 1965; tabulated e.g. in Greene & Heckman, *The
Clinical Measurement of Joint Motion*, AAOS 1994): shoulder flexion 180, extension 60, abduction 180,
internal/external rotation 70/90; elbow flexion 150; hip flexion 120, extension 30, abduction 45,
adduction 30, rotation 45/45; knee flexion 135; cervical flexion/extension 45/45, lateral 45, rotation 60;
thoracolumbar flexion 80, extension 25, lateral 35, rotation 45. The shoulder girdle (clavicle) and the
pelvis segments get small ranges (elevation 30, depression 10, protraction/retraction 25; pelvic tilt
15/20). Shoulder adduction across the body is given 45 (AAOS lists 0 from the anatomical position, which
would forbid any arm in front of the trunk), elbow and knee hyperextension 10, and hinge joints ±15
off-plane to tolerate skeleton noise. These are documented engineering choices, not AAOS figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import LimitViolation
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.theorem import line_rotation
from pose2robot.vecmath import clip1

_X, _Y, _Z = np.eye(3)


@dataclass(frozen=True)
class SwingTwistLimit:
    """Limits of one segment rotation. Angles in degrees; axes are unit vectors of the rest frame."""

    rest_dir: tuple[float, float, float]
    axis_a: tuple[float, float, float]
    axis_b: tuple[float, float, float]
    a_pos: float
    a_neg: float
    b_pos: float
    b_neg: float
    twist_min: float
    twist_max: float

    def swing_twist_deg(self, r: np.ndarray) -> tuple[float, float, float]:
        """(swing angle, swing azimuth from +axis_a towards +axis_b, twist angle), degrees."""
        rest = np.asarray(self.rest_dir)
        moved = r @ rest
        swing = float(np.degrees(np.arccos(clip1(float(moved @ rest)))))
        azimuth = float(np.degrees(np.arctan2(moved @ np.asarray(self.axis_b), moved @ np.asarray(self.axis_a))))
        # twist: rotation left after undoing the swing, measured about the rest direction
        twist_r = line_rotation(moved, rest) @ r
        ref = np.asarray(self.axis_a)
        turned = twist_r @ ref
        twist = float(np.degrees(np.arctan2(np.cross(ref, turned) @ rest, ref @ turned)))
        return swing, azimuth, twist

    def swing_limit_deg(self, azimuth_deg: float) -> float:
        """Cone half-angle in the swing direction ``azimuth_deg`` (elliptical between the quadrant limits)."""
        ca, sa = np.cos(np.radians(azimuth_deg)), np.sin(np.radians(azimuth_deg))
        la = self.a_pos if ca >= 0 else self.a_neg
        lb = self.b_pos if sa >= 0 else self.b_neg
        if la <= 0 or lb <= 0:
            return float(la if abs(ca) > abs(sa) else lb)
        return float(1.0 / np.sqrt((ca / la) ** 2 + (sa / lb) ** 2))

    def violations(self, r: np.ndarray, tol_deg: float = 0.0) -> list[str]:
        """Describe every limit the rotation ``r`` (3, 3) breaks (empty if none)."""
        return [v.text for v in self.limit_violations(r, tol_deg)]

    def limit_violations(self, r: np.ndarray, tol_deg: float = 0.0, joint: str = "") -> list[LimitViolation]:
        """Every limit ``r`` breaks, as fields (degrees): the swing against [0, cone half-angle towards its
        azimuth], the twist against [twist_min, twist_max]. ``joint`` names the segment in the fields."""
        swing, azimuth, twist = self.swing_twist_deg(r)
        out = []
        limit = self.swing_limit_deg(azimuth)
        if swing > limit + tol_deg:
            text = f"swing {swing:.1f}° towards azimuth {azimuth:.0f}° exceeds its {limit:.1f}° limit"
            out.append(LimitViolation(joint, swing, 0.0, limit, "deg", "swing", text))
        if not (self.twist_min - tol_deg <= twist <= self.twist_max + tol_deg):
            text = f"twist {twist:.1f}° outside [{self.twist_min:.0f}°, {self.twist_max:.0f}°]"
            out.append(LimitViolation(joint, twist, self.twist_min, self.twist_max, "deg", "twist", text))
        return out


def _side(sign: float) -> tuple[float, float, float]:
    return (0.0, sign, 0.0)


def _build() -> dict[J, SwingTwistLimit]:
    up, down, fwd = (0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)
    lim = {
        J.NECK: SwingTwistLimit(up, fwd, _side(1), 80, 25, 35, 35, -45, 45),  # spine; +x = flexion
        J.HEAD: SwingTwistLimit(up, fwd, _side(1), 45, 45, 45, 45, -60, 60),
    }
    for name, s in (("LEFT", 1.0), ("RIGHT", -1.0)):
        lat = _side(s)
        # clavicle: rest points laterally; axis_a forward (protraction), axis_b up (elevation)
        lim[J[f"{name}_SHOULDER"]] = SwingTwistLimit(lat, fwd, up, 25, 25, 30, 10, -20, 20)
        # upper arm: +x flexion 180 / extension 60; lateral abduction 180 / medial 45
        # twist about the arm: ±90 covers internal 70 / external 90 for either sign convention
        lim[J[f"{name}_ELBOW"]] = SwingTwistLimit(down, fwd, lat, 180, 60, 180, 45, -90, 90)
        lim[J[f"{name}_WRIST"]] = SwingTwistLimit(down, fwd, lat, 150, 10, 15, 15, -90, 90)  # forearm
        lim[J[f"{name}_HIP"]] = SwingTwistLimit(lat, fwd, up, 15, 15, 20, 20, -15, 15)  # pelvis segment
        lim[J[f"{name}_KNEE"]] = SwingTwistLimit(down, fwd, lat, 120, 30, 45, 30, -45, 45)  # thigh
        lim[J[f"{name}_ANKLE"]] = SwingTwistLimit(down, fwd, lat, 10, 135, 15, 15, -30, 30)  # shank
    return lim


#: Range of motion of every non-root joint's local rotation.
RANGE_OF_MOTION: dict[J, SwingTwistLimit] = _build()


def rom_violations(r_local: np.ndarray, tol_deg: float = 0.0) -> dict[str, list[str]]:
    """Range-of-motion problems of a pose, per joint name (only joints with problems are listed)."""
    out = {}
    for j, limit in RANGE_OF_MOTION.items():
        problems = limit.violations(r_local[j], tol_deg)
        if problems:
            out[j.key] = problems
    return out
