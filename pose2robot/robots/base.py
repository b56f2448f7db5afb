"""What every robot profile offers: joint table, limits, FK, the mapping from the human twin, a transport.

A profile is one robot: ``name``, ``joint_names`` (the order of every joint vector and of the transport),
sorted position limits and velocity limits, a ``home_rad`` pose inside the limits, forward kinematics,
and ``map_twin`` (human twin pose -> :class:`RobotMapping`). Shared here, the same for every robot:

* mirroring (``mirror=True``: the person's left arm drives the robot's right arm; the twin pose is reflected
  through its own sagittal plane, see :func:`mirror_twin`);
* the limit check (no target outside the limits ever leaves a mapping);
* accuracy type II and the arm direction errors (``mapping/accuracy.py``, as for YuMi): the twin's arms in
  its chest frame against the robot's arm "bones" (shoulder, elbow, wrist along the robot's link axes) in
  the robot frame identified with the chest (YuMi ``yumi_body``, InMoov ``torso_link``, NAO ``torso``).

Angles in radians; lengths in metres.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from pose2robot.errors import InvalidInput
from pose2robot.mapping.accuracy import Accuracy, accuracy
from pose2robot.mapping.retarget import chest_arms
from pose2robot.twins.axis_limits import check_axis_limits, describe_violations
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.model import TwinPose, mirror_twin
from pose2robot.twins.human.skeleton import mirror_skeleton

if TYPE_CHECKING:
    from pose2robot.robots.link.client import RobotLinkClient


@dataclass(frozen=True, eq=False)
class RobotMapping:
    """One mapped pose: the twin, the robot's joint targets (``joint_names`` order, rad, within limits),
    accuracy type II, both sides' arms (human in the chest frame, robot in its chest-equivalent frame) and
    the joints the mapping had to hold at a limit (``saturated``: the pose is not fully reachable)."""

    robot: str
    joint_names: tuple[str, ...]
    q_rad: np.ndarray
    twin: TwinPose
    accuracy: Accuracy
    human_arms_chest: dict[str, np.ndarray]
    robot_arms: dict[str, np.ndarray]
    saturated: tuple[str, ...] = field(default=())
    limits_ok: bool = True
    source: Any = None  # the robot-specific result (YuMi: retarget.MappingResult), if any

    @property
    def reachable(self) -> bool:
        return not self.saturated

    def robot_joints(self) -> dict[str, float]:
        return {name: float(v) for name, v in zip(self.joint_names, self.q_rad, strict=True)}

    def direction_errors_deg(self) -> np.ndarray:
        """(4,) upper arm and forearm direction errors, left then right (deg)."""
        a = self.accuracy
        return np.array(
            [
                a.left.upper_arm_direction_error_deg,
                a.left.forearm_direction_error_deg,
                a.right.upper_arm_direction_error_deg,
                a.right.forearm_direction_error_deg,
            ]
        )

    def to_json(self) -> dict[str, Any]:
        """The ``pose2robot map --json`` object. YuMi's is unchanged (no ``robot.name``); other robots name
        themselves in ``robot.name``."""
        if self.source is not None and hasattr(self.source, "to_json"):
            return dict(self.source.to_json())
        return {
            "human_twin": self.twin.to_json(),
            "robot": {
                "name": self.robot,
                "joints": self.robot_joints(),
                "order": list(self.joint_names),
                "units": "rad",
            },
            "accuracy": {"type_ii": self.accuracy.to_json()},
            "limits_ok": self.limits_ok,
            "saturated": list(self.saturated),
        }


class RobotProfile(ABC):
    """Base class of the robot profiles (``robots/{yumi,inmoov,nao}.py``); see the module docstring."""

    name: str
    joint_names: tuple[str, ...]
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_rad_s: np.ndarray
    home_rad: np.ndarray
    #: Name of the robot link whose frame is identified with the human twin's chest frame.
    chest_link: str

    # ---- robot-specific -----------------------------------------------------------------------------
    @abstractmethod
    def map_twin(self, twin_pose: TwinPose) -> RobotMapping:
        """Map a (corrected) human twin pose; every target within limits."""

    @abstractmethod
    def fk(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        """``T_base_link`` (4, 4) of the robot's links for a joint vector."""

    @abstractmethod
    def arm_bones(self, q_rad: np.ndarray) -> dict[str, np.ndarray]:
        """Each arm's shoulder, elbow, wrist (3, 3) in the chest-equivalent frame (m)."""

    # ---- shared -------------------------------------------------------------------------------------
    def map(self, twin_pose: TwinPose, mirror: bool = False) -> RobotMapping:
        """``q = profile.map(twin, mirror=...)``: map a twin pose, mirrored first if asked."""
        return self.map_twin(mirror_twin(twin_pose) if mirror else twin_pose)

    def map_skeleton(self, p: np.ndarray, mirror: bool = False) -> RobotMapping:
        """Correct the twin to a skeleton (15, 3) (mirrored first if asked) and map it."""
        p = np.asarray(p, dtype=float)
        return self.map_twin(correct_twin(mirror_skeleton(p) if mirror else p))

    def vector(self, joints: dict[str, float], base: np.ndarray | None = None) -> np.ndarray:
        """A joint vector from a name -> rad mapping; joints not named keep ``base`` (default: home)."""
        q = np.array(self.home_rad if base is None else base, dtype=float)
        for name, v in joints.items():
            if name not in self.joint_names:
                raise InvalidInput(f"{name!r} is not a {self.name} joint; joints: {list(self.joint_names)}")
            q[self.joint_names.index(name)] = float(v)
        return q

    def limit_violations(self, q_rad: np.ndarray, tol_rad: float = 0.0) -> list[str]:
        """Describe every joint that is non-finite or outside its limits (empty if none)."""
        return describe_violations(self.joint_names, q_rad, self.lower_rad, self.upper_rad, tol_rad, self.name)

    def check_limits(self, q_rad: np.ndarray, context: str = "") -> np.ndarray:
        """The joint vector as floats, or :class:`JointLimitError` (with fields) naming every joint out of its
        limits (:class:`InvalidInput` for a wrong shape or a non-finite value)."""
        check_axis_limits(
            self.joint_names,
            q_rad,
            self.lower_rad,
            self.upper_rad,
            0.0,
            context or f"{self.name} joint limits violated",
        )
        return np.asarray(q_rad, dtype=float)

    def pose_accuracy(self, result: RobotMapping, q_actual_rad: np.ndarray) -> Accuracy:
        """Accuracy type II of a robot pose (e.g. a read-back) against the mapped human twin."""
        return accuracy(result.human_arms_chest, self.arm_bones(q_actual_rad))

    def _result(self, twin_pose: TwinPose, q: np.ndarray, saturated: list[str]) -> RobotMapping:
        """Finish a mapping: limit check (a wrong command must never leave), arms, accuracy type II."""
        self.check_limits(q, f"{self.name} mapping produced out-of-limit targets")  # unreachable by construction
        human = chest_arms(twin_pose)
        robot_arms = self.arm_bones(q)
        q.setflags(write=False)
        return RobotMapping(
            self.name, self.joint_names, q, twin_pose, accuracy(human, robot_arms), human, robot_arms, tuple(saturated)
        )

    def client(self, host: str = "127.0.0.1", port: int | None = None, **options: Any) -> RobotLinkClient:
        """The transport to this robot (see ``robots/link/``); YuMi overrides it with its PLC client."""
        from pose2robot.robots.link.client import RobotLinkClient

        return RobotLinkClient(self, host, port if port is not None else self.default_port, **options)

    default_port: int = 0


class UrdfProfile(RobotProfile):
    """A profile whose model is a shipped URDF read by the generic tree FK (``twins/kinematics.py``)."""

    urdf_parts: tuple[str, ...] = ()

    def __init__(self) -> None:
        from pose2robot.resources import asset_path
        from pose2robot.twins.kinematics import KinematicTree

        self.model = KinematicTree.load(asset_path(*self.urdf_parts), what=f"{self.name} URDF")
        self.joint_names = self.model.joint_names
        self.lower_rad = self.model.lower_rad
        self.upper_rad = self.model.upper_rad
        self.velocity_rad_s = self.model.velocity_rad_s
        self._index = {n: i for i, n in enumerate(self.joint_names)}

    def fk(self, q_rad: np.ndarray, links: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        return self.model.fk(q_rad, links)

    def chest_fk(self, q_rad: np.ndarray, links: tuple[str, ...]) -> dict[str, np.ndarray]:
        """``T_chest_link`` of ``links`` (the chest-equivalent frame as base)."""
        poses = self.model.fk(q_rad, (self.chest_link, *links))
        inv = np.linalg.inv(poses[self.chest_link])
        return {k: inv @ poses[k] for k in links}

    def clip(self, q: np.ndarray, names: tuple[str, ...], saturated: list[str], tol_rad: float = 1e-9) -> None:
        """Clip the named joints of ``q`` into their limits in place; name each clipped joint in ``saturated``."""
        for name in names:
            i = self._index[name]
            v = float(np.clip(q[i], self.lower_rad[i], self.upper_rad[i]))
            if abs(v - q[i]) > tol_rad:
                saturated.append(name)
            q[i] = v
