"""The InMoov profile: paper 000's Euler mapping from the human twin's joint rotations (models/inmoov/).

Frames: InMoov ``torso_link`` is identified with the twin's chest frame (x forward, y left, z up); at the
zero pose every arm joint frame is aligned with it and the arms hang down, like the twin's rest pose, so a
twin rotation and the same robot rotation mean the same posture. Per side ``s`` in {l, r}:

* **shoulder 3 -> 3** (paper Eq. 3–4): the upper arm's rotation in the chest frame,
  ``R = G_chest^T G_upper_arm``, split as ``Rx(out) Ry(lift) Rz(roll)`` — the robot's own axis order
  ``s_shoulder_out_joint`` (x) -> ``s_shoulder_lift_joint`` (y) -> ``s_upper_arm_roll_joint`` (z) — and
  mapped angle for angle (of the two Euler solutions, the one that needs the least clipping).
* **elbow 2 -> 1** (Eq. 7): ``Ω = π − arccos(cos φ cos θ)`` of the forearm's rotation in the upper arm
  (x along the forearm link), ``s_elbow_flex_joint = Ω − π`` (negative = flexion, about the same hinge
  as the twin's elbow).
* **neck 3 -> 2** (Eq. 8): the head's rotation in the chest frame split ZYX, ``head_pan_joint = φ``,
  ``head_tilt_joint = θ``; ψ (roll) is abandoned, ``head_roll_joint`` stays 0.
* **waist 3 -> 2** (this project, same rule): the spine's rotation in the pelvis frame split
  ``Rz(pan) Rx(roll) Ry(pitch)`` (the robot's order waist_pan (z) -> waist_roll (x)); pitch is abandoned.

Every angle is clipped to the sorted limits; clipped arm joints are ``saturated``. When the shoulder is
held at a limit (the paper does not say what then), roll and elbow are re-aimed at the person's forearm
direction from the clipped shoulder (closed form) instead of copying the Euler angles. Wrists, fingers,
jaw and eyes carry no skeleton information and stay at home.

Home: the zero pose lies outside two joint groups' limits (shoulder_out 5..60°, elbow_flex −15..−80/85°),
so home is the zero pose clipped into the limits: shoulder_out ±5°, elbow_flex −15°, everything else 0.
"""

from __future__ import annotations

import math

import numpy as np

from pose2robot.mapping.euler import elbow_omega, euler_from_matrix, euler_solutions, matrix_from_euler
from pose2robot.robots.base import RobotMapping, UrdfProfile
from pose2robot.twins.human.joints import ARM_JOINTS, HumanJoint
from pose2robot.twins.human.model import TwinPose

J = HumanJoint
_LETTER = {"left": "l", "right": "r"}
#: Upper arm (roll joint -> elbow axis) and forearm (elbow -> hand frame) lengths along the link axes (m).
UPPER_ARM_M = 0.2235
FOREARM_M = 0.2885
_DOWN = np.array([0.0, 0.0, -1.0])


def arm_joint_names(side: str) -> tuple[str, str, str, str, str]:
    s = _LETTER[side]
    return (
        f"{s}_shoulder_out_joint",
        f"{s}_shoulder_lift_joint",
        f"{s}_upper_arm_roll_joint",
        f"{s}_elbow_flex_joint",
        f"{s}_wrist_roll_joint",
    )


class InmoovProfile(UrdfProfile):
    name = "inmoov"
    chest_link = "torso_link"
    urdf_parts = ("models", "inmoov", "inmoov.urdf")
    default_port = 5800

    def __init__(self) -> None:
        super().__init__()
        self.home_rad = np.clip(np.zeros(len(self.joint_names)), self.lower_rad, self.upper_rad)
        self.home_rad.setflags(write=False)
        self._lo = dict(zip(self.joint_names, self.lower_rad, strict=True))
        self._hi = dict(zip(self.joint_names, self.upper_rad, strict=True))

    # ---- mapping ------------------------------------------------------------------------------------
    def map_twin(self, twin_pose: TwinPose) -> RobotMapping:
        g = twin_pose.g
        chest = g[J.NECK]
        q = np.array(self.home_rad)
        saturated: list[str] = []
        body_clipped: list[str] = []
        for side in ("left", "right"):
            saturated += self._map_arm(q, side, chest, g)
        pan, roll, _pitch = euler_from_matrix(g[J.PELVIS].T @ chest, "ZXY")
        self._set(q, {"waist_pan_joint": pan, "waist_roll_joint": roll}, body_clipped)
        phi, theta, _psi = euler_from_matrix(chest.T @ g[J.HEAD], "ZYX")
        self._set(q, {"head_pan_joint": phi, "head_tilt_joint": theta, "head_roll_joint": 0.0}, body_clipped)
        return self._result(twin_pose, q, saturated)

    def _map_arm(self, q: np.ndarray, side: str, chest: np.ndarray, g: np.ndarray) -> list[str]:
        _, elbow_j, wrist_j = ARM_JOINTS[side]
        out_n, lift_n, roll_n, elbow_n, _wrist_n = arm_joint_names(side)
        R_upper = chest.T @ g[elbow_j]  # upper arm segment (ends at the elbow) in the chest frame
        R_fore = g[elbow_j].T @ g[wrist_j]  # forearm in the upper arm
        names = (out_n, lift_n, roll_n)
        best = min(euler_solutions(R_upper, "XYZ"), key=lambda s: self._clip_cost(names, s))
        saturated: list[str] = []
        self._set(q, dict(zip(names, best, strict=True)), saturated)
        if not saturated:
            flex = elbow_omega(R_fore, _DOWN) - math.pi
            self._set(q, {elbow_n: flex}, saturated)
            return saturated
        # shoulder held at a limit: re-aim roll and elbow at the person's forearm from the clipped shoulder
        i_out, i_lift = self._index[out_n], self._index[lift_n]
        R_ab = matrix_from_euler((q[i_out], q[i_lift], 0.0), "XYZ")
        f = R_ab.T @ (chest.T @ g[wrist_j] @ _DOWN)  # forearm direction after out and lift
        bend = math.acos(max(-1.0, min(1.0, -float(f[2]))))
        roll = math.atan2(float(f[1]), float(f[0])) if math.hypot(f[0], f[1]) > 1e-9 else float(best[2])
        self._set(q, {roll_n: roll, elbow_n: -bend}, saturated)
        return list(dict.fromkeys(saturated))

    def _clip_cost(self, names: tuple[str, ...], angles: tuple[float, float, float]) -> float:
        cost = 0.0
        for n, v in zip(names, angles, strict=True):
            cost += max(0.0, self._lo[n] - v) + max(0.0, v - self._hi[n])
        return cost

    def _set(self, q: np.ndarray, values: dict[str, float], clipped: list[str]) -> None:
        for name, v in values.items():
            q[self._index[name]] = v
        self.clip(q, tuple(values), clipped)

    # ---- kinematics ---------------------------------------------------------------------------------
    def arm_bones(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        """Shoulder = upper_arm_roll joint, elbow and wrist along the roll axes (bicep and forearm −z)."""
        links = tuple(f"{_LETTER[s]}_{k}_link" for s in ("left", "right") for k in ("bicep", "forearm"))
        T = self.chest_fk(q_rad, links)
        out = {}
        for side in ("left", "right"):
            s = _LETTER[side]
            bicep, fore = T[f"{s}_bicep_link"], T[f"{s}_forearm_link"]
            shoulder = bicep[:3, 3]
            elbow = shoulder - UPPER_ARM_M * bicep[:3, 2]
            out[side] = np.stack([shoulder, elbow, elbow - FOREARM_M * fore[:3, 2]])
        return out
