"""The NAO profile: arm directions of the human twin -> NAO's 5 arm joints per side, head yaw/pitch (models/nao/).

Frames: NAO ``torso`` is identified with the twin's chest frame (x forward, y left, z up). NAO's zero pose
has the arms straight forward; the upper arm is the ElbowYaw axis (x of ``*Bicep``), the forearm the
WristYaw axis (x of ``*ForeArm``). Per side (paper 002 names the right arm's joints RSP, RSR, REY, RER, RWY):

* **shoulder pitch / roll** aim the upper arm ``u`` (unit, chest frame): ``u = Ry(P) Rz(R) x``, so
  ``R = asin(u_y)``, ``P = atan2(−u_z, u_x)`` (the solution with cos R > 0; the other needs |R| > 90°,
  outside both arms' roll limits).
* **elbow yaw / roll** aim the forearm ``f`` in the frame left after the (clipped) shoulder,
  ``f' = (Ry(P) Rz(R))^T f = Rx(Y) Rz(E) x``: ``E = ∓acos(f'_x)`` (left arm negative, right positive, as
  NAO's limits), ``Y = atan2(∓f'_z, ∓f'_y)``. With a straight arm Y is taken from the twin's elbow hinge.
* **wrist yaw** and **hand** carry no skeleton information: home (0, hand closed).
* **head**: the head's rotation in the chest frame split ZYX, ``HeadYaw = φ``, ``HeadPitch = θ`` (as
  paper 000's neck rule); ψ (roll) is lost: NAO has no head roll.
* **legs** stay in the home stance (see ``HOME_LEGS_RAD``).

What the 2-DoF shoulder loses: the upper-arm twist. NAO carries it in ElbowYaw (after the shoulder), so a
direction pair (u, f) is still matched exactly when inside the limits, but the elbow yaw must absorb it and
is limited to ±119.5°; the wrist's own twist (WristYaw) is unknown from a 15-joint skeleton. NAO cannot
straighten its elbow (|ElbowRoll| >= 2°) and cannot lift the arm sideways past 76° or cross it past 18°.
Every angle is clipped to the limits; clipped arm joints are ``saturated``.

Home: arms hanging down (ShoulderPitch +90°), elbows at their 2° minimum bend, head forward, legs in a
symmetric crouch with the soles parallel to the torso's ground plane (hip pitch + knee + ankle pitch = 0).
"""

from __future__ import annotations

import math

import numpy as np

from pose2robot.mapping.euler import axis_rotation, euler_from_matrix
from pose2robot.robots.base import RobotMapping, UrdfProfile
from pose2robot.twins.human.joints import ARM_JOINTS, HumanJoint
from pose2robot.twins.human.model import TwinPose

J = HumanJoint
_PREFIX = {"left": "L", "right": "R"}
UPPER_ARM_M = 0.105
FOREARM_M = 0.05595 + 0.05775  # elbow -> wrist -> gripper frame
#: Home stance of the legs (rad): HipPitch −0.35, KneePitch 0.70, AnklePitch −0.35 (soles stay level).
HOME_LEGS_RAD = {
    f"{s}{j}": v for s in "LR" for j, v in (("HipPitch", -0.35), ("KneePitch", 0.70), ("AnklePitch", -0.35))
}
HOME_ARMS_RAD = {f"{s}ShoulderPitch": math.pi / 2 for s in "LR"}


def arm_joint_names(side: str) -> tuple[str, str, str, str, str]:
    s = _PREFIX[side]
    return (f"{s}ShoulderPitch", f"{s}ShoulderRoll", f"{s}ElbowYaw", f"{s}ElbowRoll", f"{s}WristYaw")


class NaoProfile(UrdfProfile):
    name = "nao"
    chest_link = "torso"
    urdf_parts = ("models", "nao", "nao.urdf")
    default_port = 5810

    def __init__(self) -> None:
        super().__init__()
        home = np.zeros(len(self.joint_names))
        for name, v in {**HOME_LEGS_RAD, **HOME_ARMS_RAD}.items():
            home[self._index[name]] = v
        self.home_rad = np.clip(home, self.lower_rad, self.upper_rad)  # elbows: 0 -> ±2°
        self.home_rad.setflags(write=False)

    def map_twin(self, twin_pose: TwinPose) -> RobotMapping:
        g = twin_pose.g
        chest = g[J.NECK]
        q = np.array(self.home_rad)
        saturated: list[str] = []
        for side in ("left", "right"):
            self._map_arm(q, side, twin_pose, chest, saturated)
        phi, theta, _psi = euler_from_matrix(chest.T @ g[J.HEAD], "ZYX")
        q[self._index["HeadYaw"]], q[self._index["HeadPitch"]] = phi, theta
        self.clip(q, ("HeadYaw", "HeadPitch"), [])
        return self._result(twin_pose, q, saturated)

    def _map_arm(self, q: np.ndarray, side: str, pose: TwinPose, chest: np.ndarray, saturated: list[str]) -> None:
        sj, ej, wj = ARM_JOINTS[side]
        pitch_n, roll_n, yaw_n, eroll_n, _ = arm_joint_names(side)
        u = chest.T @ (pose.p_m[ej] - pose.p_m[sj])
        f = chest.T @ (pose.p_m[wj] - pose.p_m[ej])
        u, f = u / np.linalg.norm(u), f / np.linalg.norm(f)
        roll = math.asin(max(-1.0, min(1.0, float(u[1]))))
        pitch = math.atan2(-float(u[2]), float(u[0])) if math.hypot(u[0], u[2]) > 1e-9 else math.pi / 2
        q[self._index[pitch_n]], q[self._index[roll_n]] = pitch, roll
        self.clip(q, (pitch_n, roll_n), saturated)
        R_sh = axis_rotation(1, q[self._index[pitch_n]]) @ axis_rotation(2, q[self._index[roll_n]])
        fp = R_sh.T @ f
        sign = -1.0 if side == "left" else 1.0
        eroll = sign * math.acos(max(-1.0, min(1.0, float(fp[0]))))
        if math.hypot(fp[1], fp[2]) > 1e-6:
            yaw = math.atan2(sign * float(fp[2]), sign * float(fp[1]))
        else:  # straight arm: the twin's elbow hinge (positive rotation about it = flexion) sets the yaw
            h = R_sh.T @ (chest.T @ pose.g[ej] @ np.array([0.0, -1.0, 0.0]))
            # flexion is about -z of the elbow frame (left, E < 0) or +z (right, E > 0): Rx(Y) z = sign * h
            yaw = math.atan2(-sign * float(h[1]), sign * float(h[2]))
        q[self._index[yaw_n]], q[self._index[eroll_n]] = yaw, eroll
        self.clip(q, (yaw_n, eroll_n), saturated)

    def arm_bones(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        """Shoulder = shoulder joint, elbow and wrist along the ElbowYaw and WristYaw axes (x)."""
        T = self.chest_fk(q_rad, tuple(f"{_PREFIX[s]}{k}" for s in ("left", "right") for k in ("Bicep", "ForeArm")))
        out = {}
        for side in ("left", "right"):
            bicep, fore = T[f"{_PREFIX[side]}Bicep"], T[f"{_PREFIX[side]}ForeArm"]
            shoulder = bicep[:3, 3]
            elbow = shoulder + UPPER_ARM_M * bicep[:3, 0]
            out[side] = np.stack([shoulder, elbow, elbow + FOREARM_M * fore[:3, 0]])
        return out
