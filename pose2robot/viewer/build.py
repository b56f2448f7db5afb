"""Build the viewer's :class:`~pose2robot.viewer.scene.Scene` of one transfer: both twins side by side.

Layout (world frame = the robot's frame placed in the room; x forward, y robot's left, z up, m):

* **Robot twin** of the transfer's robot (``transfer.mapping.robot``), facing +x, posed by its ``fk(q_rad)``:
  YuMi's ``yumi_body`` on a table top at ``(0, 0, table_height_m)``; InMoov and NAO standing on the floor
  (their URDF root raised so that the lowest point of their home pose's meshes is at z = 0, no table).
* **Human twin** beside it, to the robot's right, pelvis at ``(0, human_y_m, pelvis height)``, facing +x
  too — both face the same way, so with the default (non-mirrored) mapping the person's left arm and the
  robot's left arm are on the same side of the picture and the two arm curves look alike. The twin is
  shown in its own body frame (pelvis frame from hips and spine), standing upright on the floor.
* **Skeleton**: the mapped input skeleton (estimate or given skeleton; reflected when ``mirror``) drawn on
  the human twin, root-aligned in its body frame and scaled to the twin (``twins/human/frames.py``).
  An optional ground-truth skeleton is drawn the same way.
* **Bezier curves** (Eq. 19): each arm's 6th-degree curve with its 7 sample points ``C(k/6)``, the
  human's on the human twin (its shoulder–elbow–wrist) and the robot's on the robot (its arm bones,
  ``RobotMapping.robot_arms`` in the robot's chest-equivalent frame; YuMi ``mapping/ik.arm_bones``).

Node paths: ``robot/table``, ``robot/<link>``, ``human/<part>``, ``skeleton/{bones,joints}``,
``ground_truth/{bones,joints}``, ``curves/{human,robot}/{left,right}`` (dense strip) and
``curves/{human,robot}/{left,right}_samples`` (points).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from pose2robot.errors import InvalidInput
from pose2robot.mapping.bezier import arm_samples, equidistant_control_points, evaluate
from pose2robot.robots import get_profile
from pose2robot.twins.human.anthropometry import DEFAULT_STATURE_M, RATIOS
from pose2robot.twins.human.frames import align_to_twin
from pose2robot.twins.human.joints import ARM_JOINTS, PARENT_INDEX, SIDES, HumanJoint
from pose2robot.twins.human.meshes import load_part_meshes, part_specs
from pose2robot.twins.human.model import TwinPose
from pose2robot.twins.human.skeleton import Skeleton, mirror_skeleton
from pose2robot.twins.yumi.model import YumiModel
from pose2robot.viewer.robot_visuals import default_visuals, load_visual_mesh, robot_visuals
from pose2robot.viewer.scene import RGB, CameraView, LineNode, MeshNode, Node, PointsNode, Scene

if TYPE_CHECKING:
    from pose2robot.pipeline import Transfer

J = HumanJoint
CURVE_POINTS = 49
_BONES = [(p, j) for j, p in enumerate(PARENT_INDEX) if p >= 0]


@dataclass(frozen=True)
class Layout:
    """Placement and colours. ``human_y_m``: the human twin's sideways offset (negative: robot's right)."""

    human_y_m: float = -1.1
    table_height_m: float = 0.85
    table_size_m: tuple[float, float] = (0.7, 0.9)
    human_rgb: RGB = (0.93, 0.74, 0.60)
    human_opacity: float = 0.55
    robot_opacity: float = 0.75
    table_rgb: RGB = (0.55, 0.45, 0.35)
    skeleton_rgb: RGB = (0.10, 0.35, 0.95)
    ground_truth_rgb: RGB = (0.05, 0.65, 0.20)
    human_curve_rgb: RGB = (0.95, 0.45, 0.05)
    robot_curve_rgb: RGB = (0.85, 0.05, 0.45)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.human_y_m) and self.table_height_m >= 0 and min(self.table_size_m) > 0):
            raise InvalidInput("layout: human_y_m must be finite, table height >= 0 and table size > 0")
        if not (0 < self.human_opacity <= 1 and 0 < self.robot_opacity <= 1):
            raise InvalidInput("layout: opacities must lie in (0, 1]")

    def T_world_robot(self) -> np.ndarray:
        T = np.eye(4)
        T[2, 3] = self.table_height_m
        return T

    def T_world_human_body(self, pose: TwinPose) -> np.ndarray:
        """The human twin's body frame in the world: pelvis above the floor at its rest height."""
        rest = pose.twin.rest_positions_m
        ankle_z = float(rest[[J.LEFT_ANKLE, J.RIGHT_ANKLE], 2].min())
        sole = ankle_z - RATIOS["ankle_height"] * pose.twin.anthropometry.stature_m
        T = np.eye(4)
        T[:3, 3] = (0.0, self.human_y_m, -sole)
        return T


def _rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def _apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def human_nodes(pose: TwinPose, layout: Layout) -> tuple[list[Node], np.ndarray]:
    """Meshes of the posed twin and ``T_world_input`` (4, 4): the pose's input frame in the world."""
    T_input_body = _rigid(pose.g[J.PELVIS], pose.p_m[J.PELVIS])
    T_world_input = layout.T_world_human_body(pose) @ np.linalg.inv(T_input_body)
    rest = load_part_meshes()
    scale = pose.twin.anthropometry.stature_m / DEFAULT_STATURE_M
    nodes: list[Node] = []
    for spec in part_specs():
        anchor = PARENT_INDEX[spec.carrier]
        T_input_part = _rigid(pose.g[spec.carrier] * scale, pose.p_m[anchor])
        mesh = rest[spec.name]
        nodes.append(
            MeshNode(
                f"human/{spec.name}",
                mesh.vertices,
                mesh.faces,
                T_world_input @ T_input_part,
                layout.human_rgb,
                layout.human_opacity,
            )
        )
    return nodes, T_world_input


def robot_nodes(q_rad: np.ndarray, layout: Layout, model: YumiModel | None = None) -> list[Node]:
    """The table and every URDF link visual at ``T_world_robot @ fk(q)[link] @ T_link_visual``."""
    model = model or YumiModel.default()
    poses = model.fk(q_rad)
    T_world_robot = layout.T_world_robot()
    nodes: list[Node] = []
    if layout.table_height_m > 0:
        w, d = layout.table_size_m
        box = trimesh.creation.box(extents=(w, d, layout.table_height_m))
        T_table = np.eye(4)
        T_table[:3, 3] = (-0.05, 0.0, layout.table_height_m / 2)
        nodes.append(MeshNode("robot/table", box.vertices, box.faces, T_table, layout.table_rgb, 1.0))
    for vis in default_visuals():
        if vis.link not in poses:
            raise InvalidInput(f"URDF visual of link {vis.link} has no pose in the YuMi model")
        mesh = load_visual_mesh(vis.mesh_path, vis.scale)
        nodes.append(
            MeshNode(
                f"robot/{vis.link}",
                mesh.vertices,
                mesh.faces,
                T_world_robot @ poses[vis.link] @ vis.T_link_visual,
                (vis.rgba[0], vis.rgba[1], vis.rgba[2]),
                min(vis.rgba[3], layout.robot_opacity),
            )
        )
    return nodes


@cache
def floor_offset_m(robot: str) -> float:
    """How far a standing robot's URDF root is raised: minus the lowest mesh vertex z at its home pose."""
    profile = get_profile(robot)
    poses = profile.fk(profile.home_rad)
    lowest = min(
        float(_apply(poses[v.link] @ v.T_link_visual, load_visual_mesh(v.mesh_path, v.scale).vertices)[:, 2].min())
        for v in robot_visuals(robot)
        if v.link in poses
    )
    return -lowest


def T_world_robot(robot: str, layout: Layout) -> np.ndarray:
    """The robot's URDF root in the world: YuMi on the table (``Layout.T_world_robot``), others on the floor."""
    if robot == "yumi":
        return layout.T_world_robot()
    T = np.eye(4)
    T[2, 3] = floor_offset_m(robot)
    return T


def profile_robot_nodes(robot: str, q_rad: np.ndarray, layout: Layout) -> list[Node]:
    """A standing robot (InMoov, NAO): every URDF link visual at ``T_world_robot @ fk(q)[link] @ T_link_visual``."""
    poses = get_profile(robot).fk(q_rad)
    T_world = T_world_robot(robot, layout)
    nodes: list[Node] = []
    seen: set[str] = set()
    for vis in robot_visuals(robot):
        path = f"robot/{vis.link}" if vis.link not in seen else f"robot/{vis.link}_{len(seen)}"
        seen.add(vis.link)
        if vis.link not in poses:
            raise InvalidInput(f"URDF visual of link {vis.link} has no pose in the {robot} model")
        mesh = load_visual_mesh(vis.mesh_path, vis.scale)
        nodes.append(
            MeshNode(
                path,
                mesh.vertices,
                mesh.faces,
                T_world @ poses[vis.link] @ vis.T_link_visual,
                (vis.rgba[0], vis.rgba[1], vis.rgba[2]),
                min(vis.rgba[3], layout.robot_opacity),
            )
        )
    return nodes


def skeleton_nodes(name: str, p_world: np.ndarray, rgb: RGB) -> list[Node]:
    """Bones as line segments and joints as points of a (15, 3) world-frame skeleton."""
    segs = np.array([[p_world[a], p_world[b]] for a, b in _BONES]).reshape(-1, 3)
    return [LineNode(f"{name}/bones", segs, rgb, strip=False), PointsNode(f"{name}/joints", p_world, rgb, size_m=0.03)]


def curve_nodes(owner: str, arms_world: dict[str, np.ndarray], rgb: RGB) -> list[Node]:
    """Per arm (3, 3 world): the dense Bezier curve through its equidistant control points and the 7
    sample points C(k/6)."""
    u = np.linspace(0.0, 1.0, CURVE_POINTS)
    nodes: list[Node] = []
    for side in SIDES:
        arm = arms_world[side]
        nodes.append(
            LineNode(f"curves/{owner}/{side}", evaluate(equidistant_control_points(arm), u), rgb, width_px=3.0)
        )
        nodes.append(PointsNode(f"curves/{owner}/{side}_samples", arm_samples(*arm), rgb, size_m=0.04))
    return nodes


def build_scene(
    transfer: Transfer,
    layout: Layout = Layout(),
    mirror: bool = False,
    ground_truth_m: Skeleton | np.ndarray | None = None,
    model: YumiModel | None = None,
) -> Scene:
    """The scene of one ``pipeline.Transfer`` (module docstring). ``mirror``: the transfer was mapped
    with ``MappingConfig(mirror=True)`` (skeletons are then reflected like the mapping input)."""
    mapping = transfer.mapping
    pose = mapping.twin
    robot = mapping.robot
    if robot == "yumi":
        nodes = robot_nodes(mapping.q_rad, layout, model)
        T_world_chest = layout.T_world_robot()
    else:
        nodes = profile_robot_nodes(robot, mapping.q_rad, layout)
        profile = get_profile(robot)
        T_world_chest = T_world_robot(robot, layout) @ profile.fk(mapping.q_rad)[profile.chest_link]
    human, T_world_input = human_nodes(pose, layout)
    nodes += human
    T_world_body = layout.T_world_human_body(pose)
    for name, p, rgb in (
        ("skeleton", transfer.skeleton, layout.skeleton_rgb),
        ("ground_truth", ground_truth_m, layout.ground_truth_rgb),
    ):
        if p is not None:
            p_shown = mirror_skeleton(p) if mirror else np.asarray(p, dtype=float)
            nodes += skeleton_nodes(name, _apply(T_world_body, align_to_twin(p_shown, pose.twin)), rgb)
    human_arms = {s: _apply(T_world_input, pose.p_m[list(ARM_JOINTS[s])]) for s in SIDES}
    robot_arms = {s: _apply(T_world_chest, mapping.robot_arms[s]) for s in SIDES}
    nodes += curve_nodes("human", human_arms, layout.human_curve_rgb)
    nodes += curve_nodes("robot", robot_arms, layout.robot_curve_rgb)
    target = np.array([0.0, layout.human_y_m / 2.0, 1.0])
    camera = CameraView(eye=target + np.array([2.0, -0.7, 0.4]), target=target)
    acc = mapping.accuracy
    info = {
        "transfer_id": transfer.id,
        "robot": robot,
        "source": transfer.source,
        "accuracy_type_ii_pct": {"left": acc.left.accuracy_pct, "right": acc.right.accuracy_pct, "mean": acc.mean_pct},
        "saturated": list(mapping.saturated),
    }
    return Scene(tuple(nodes), camera, info)
