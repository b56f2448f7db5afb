"""Segment lengths of the human twin from published anthropometric ratios.

Source: Drillis & Contini (1966), *Body Segment Parameters*, Report 1166-03, New York University, as
reproduced in D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed. (Wiley 2009),
Fig. 4.1 — segment lengths as fractions of stature H:

===============================  ======  ============================================
quantity                          × H    used for
===============================  ======  ============================================
top of head (vertex)             1.000   head joint height
shoulder (acromion) height       0.818   neck and shoulder joint height
hip joint (greater trochanter)   0.530   pelvis and hip joint height
knee height                      0.285   knee joint height
ankle height                     0.039   ankle joint height
shoulder width                   0.259   distance between the shoulder joints
hip width                        0.191   distance between the hip joints
upper arm                        0.186   shoulder -> elbow
forearm                          0.146   elbow -> wrist
===============================  ======  ============================================

Derived: thigh 0.245 H, shank 0.246 H. The neck joint (base of the neck, C7 level) is not in the table:
it is placed ``neck_above_shoulders`` = 0.030 H above the shoulder line — an engineering choice, since
motion-capture and photo skeletons put the base of the neck above the acromia (CMU takes here: median
6.2 cm ≈ 0.035 H), so the twin's clavicles slope down slightly as theirs do. Spine (hip level -> neck)
0.318 H, head segment (neck -> vertex) 0.152 H. The paper (001, §3.1) uses the 7th Korean anthropometric
survey, which is not available offline; Drillis & Contini's ratios are the standard published set and are
scaled by stature.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.twins.human.joints import HumanJoint as J

DEFAULT_STATURE_M = 1.75

#: Fractions of stature (Drillis & Contini 1966 via Winter 2009, Fig. 4.1).
RATIOS = {
    "head_top": 1.000,
    "shoulder_height": 0.818,
    "hip_height": 0.530,
    "knee_height": 0.285,
    "ankle_height": 0.039,
    "shoulder_width": 0.259,
    "hip_width": 0.191,
    "upper_arm": 0.186,
    "forearm": 0.146,
}
#: Height of the neck joint above the shoulder line, fraction of stature (engineering choice, see above).
NECK_ABOVE_SHOULDERS = 0.030


@dataclass(frozen=True)
class Anthropometry:
    """Stature (m) and the per-segment scale factors applied on top of the published ratios."""

    stature_m: float = DEFAULT_STATURE_M

    def __post_init__(self) -> None:
        if not (0.5 <= self.stature_m <= 2.5):
            raise InvalidInput(f"stature must be between 0.5 and 2.5 m, got {self.stature_m}")

    def rest_positions(self) -> np.ndarray:
        """(15, 3) joint positions of the rest pose in the body frame (metres).

        Rest pose: standing upright, arms hanging down beside the body, legs straight. Body frame: origin
        at the pelvis (mid-hips), x forward, y to the person's left, z up.
        """
        h = self.stature_m
        r = {k: v * h for k, v in RATIOS.items()}
        shoulder_level = r["shoulder_height"] - r["hip_height"]
        p = np.zeros((len(J), 3))
        p[J.NECK] = (0, 0, shoulder_level + NECK_ABOVE_SHOULDERS * h)
        p[J.HEAD] = (0, 0, r["head_top"] - r["hip_height"])
        for side, sign in (("LEFT", 1.0), ("RIGHT", -1.0)):
            shoulder = np.array((0, sign * r["shoulder_width"] / 2, shoulder_level))
            p[J[f"{side}_SHOULDER"]] = shoulder
            p[J[f"{side}_ELBOW"]] = shoulder - (0, 0, r["upper_arm"])
            p[J[f"{side}_WRIST"]] = shoulder - (0, 0, r["upper_arm"] + r["forearm"])
            hip = np.array((0, sign * r["hip_width"] / 2, 0))
            p[J[f"{side}_HIP"]] = hip
            p[J[f"{side}_KNEE"]] = hip - (0, 0, r["hip_height"] - r["knee_height"])
            p[J[f"{side}_ANKLE"]] = hip - (0, 0, r["hip_height"] - r["ankle_height"])
        return p
