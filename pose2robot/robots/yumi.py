"""The YuMi profile: the existing twin, mapping and PLC transport behind the common profile interface.

Nothing is re-implemented: the mapping is :func:`pose2robot.mapping.retarget.map_skeleton` /
:func:`~pose2robot.mapping.retarget.map_twin` (paper 001, closed-form aiming + bounded refinement), the
model :class:`~pose2robot.twins.yumi.model.YumiModel`, the limits ABB's (``twins/yumi/joints.py``), and the
transport the PLC client over Modbus TCP (``plc/client.py``). Home is the zero pose (inside every range).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pose2robot.mapping import retarget
from pose2robot.mapping.accuracy import Accuracy
from pose2robot.robots.base import RobotMapping, RobotProfile
from pose2robot.twins.human.model import TwinPose
from pose2robot.twins.yumi.joints import LOWER_RAD, MAX_SPEED_RAD_S, UPPER_RAD, URDF_JOINT_NAMES
from pose2robot.twins.yumi.model import YumiModel


def yumi_mapping(r: retarget.MappingResult) -> RobotMapping:
    """A YuMi mapping result as a :class:`RobotMapping` (the same arrays; ``source`` keeps ``r``)."""
    return RobotMapping(
        robot="yumi",
        joint_names=URDF_JOINT_NAMES,
        q_rad=r.q_rad,
        twin=r.twin,
        accuracy=r.accuracy,
        human_arms_chest=r.human_arms_chest,
        robot_arms=r.robot_arms_body,
        saturated=r.saturated,
        source=r,
    )


class YumiProfile(RobotProfile):
    name = "yumi"
    joint_names = URDF_JOINT_NAMES
    lower_rad = LOWER_RAD
    upper_rad = UPPER_RAD
    velocity_rad_s = MAX_SPEED_RAD_S
    home_rad = np.zeros(14)
    chest_link = "yumi_body"
    urdf_parts = ("models", "yumi", "yumi.urdf")
    default_port = 5020  # where `pose2robot plc-sim` listens; a real cell's PLC usually listens on 502

    def __init__(self) -> None:
        self.home_rad.setflags(write=False)

    def map_twin(self, twin_pose: TwinPose) -> RobotMapping:
        return yumi_mapping(retarget.map_twin(twin_pose))

    def map_skeleton(self, p: np.ndarray, mirror: bool = False) -> RobotMapping:
        return yumi_mapping(retarget.map_skeleton(p, retarget.MappingConfig(mirror=mirror)))

    def fk(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        return YumiModel.default().fk(q_rad)

    def arm_bones(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        return retarget.robot_arm_bones(q_rad)

    def pose_accuracy(self, result: RobotMapping, q_actual_rad: np.ndarray) -> Accuracy:
        """Accuracy type II of a read-back pose, with the hand-direction errors where the twin has hands."""
        if isinstance(result.source, retarget.MappingResult):
            return retarget.robot_pose_accuracy(result.source, q_actual_rad)
        return super().pose_accuracy(result, q_actual_rad)

    def client(self, host: str = "127.0.0.1", port: int | None = None, **options: Any) -> Any:
        """YuMi's transport: the PLC client (Modbus TCP, docs/plc.md)."""
        from pose2robot.plc.client import PlcClient

        return PlcClient(host, port if port is not None else self.default_port, **options)
