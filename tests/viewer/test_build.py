"""build_scene: counts, placements, human meshes vs pose_meshes, robot links vs fk and yourdfpy, curves."""

from __future__ import annotations

import numpy as np
import pytest
import yourdfpy

from pose2robot.mapping.bezier import arm_samples
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.pipeline import Pipeline
from pose2robot.resources import asset_path
from pose2robot.twins.human.joints import ARM_JOINTS, PARENT_INDEX, SIDES, HumanJoint
from pose2robot.twins.human.meshes import part_specs, pose_meshes
from pose2robot.twins.yumi.model import YumiModel
from pose2robot.viewer.build import CURVE_POINTS, Layout, build_scene
from pose2robot.viewer.robot_visuals import default_visuals
from pose2robot.viewer.scene import LineNode, MeshNode, PointsNode

from .conftest import random_skeleton

pytestmark = pytest.mark.filterwarnings("ignore:.*Scene.dump.*:DeprecationWarning")
J = HumanJoint


def _apply(T, p):
    return p @ T[:3, :3].T + T[:3, 3]


def test_node_counts_and_kinds(transfer) -> None:
    scene = build_scene(transfer)
    assert len(scene.under("human")) == len(part_specs()) == 18
    robot = scene.under("robot")
    assert len(robot) == len(default_visuals()) + 1  # + table
    assert {type(n) for n in scene.under("human") + robot} == {MeshNode}
    assert isinstance(scene.node("skeleton/bones"), LineNode)
    assert isinstance(scene.node("skeleton/joints"), PointsNode)
    assert len(scene.node("skeleton/bones").segments()) == 14
    curves = scene.under("curves")
    assert len(curves) == 8
    for owner in ("human", "robot"):
        for side in SIDES:
            assert len(scene.node(f"curves/{owner}/{side}").points) == CURVE_POINTS
            assert len(scene.node(f"curves/{owner}/{side}_samples").points) == 7
    assert not scene.under("ground_truth")


def test_human_meshes_match_pose_meshes(transfer) -> None:
    scene = build_scene(transfer)
    pose = transfer.mapping.twin
    T_input_body = np.eye(4)
    T_input_body[:3, :3], T_input_body[:3, 3] = pose.g[J.PELVIS], pose.p_m[J.PELVIS]
    T_world_input = Layout().T_world_human_body(pose) @ np.linalg.inv(T_input_body)
    for name, mesh in pose_meshes(pose):
        node = scene.node(f"human/{name}")
        np.testing.assert_allclose(node.world_vertices(), _apply(T_world_input, mesh.vertices), atol=1e-9)


def test_human_stands_beside_robot_facing_forward(transfer) -> None:
    """Whatever the skeleton's frame, the twin is shown in its body frame at the layout's place."""
    layout = Layout()
    scene = build_scene(transfer, layout)
    pelvis = scene.node("skeleton/joints").points[J.PELVIS]
    np.testing.assert_allclose(pelvis[:2], [0.0, layout.human_y_m], atol=1e-9)
    feet = np.concatenate([scene.node(f"human/{s}_foot").world_vertices() for s in SIDES])
    assert feet[:, 2].min() > -0.3 and pelvis[2] > 0.8  # stands roughly on the floor, upright
    # hips along the world y axis (left hip at +y), i.e. the person faces +x like the robot
    hips = scene.node("skeleton/joints").points[[J.LEFT_HIP, J.RIGHT_HIP]]
    d = hips[0] - hips[1]
    np.testing.assert_allclose(d / np.linalg.norm(d), [0.0, 1.0, 0.0], atol=1e-9)


def test_scene_does_not_depend_on_the_skeleton_frame() -> None:
    p = random_skeleton(5)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    a = build_scene(Pipeline().from_skeleton(p))
    b = build_scene(Pipeline().from_skeleton(3.0 * p @ R.T + [1.0, -2.0, 0.5]))
    for na, nb in zip(a.nodes, b.nodes, strict=True):
        assert na.path == nb.path
        pa = na.world_vertices() if isinstance(na, MeshNode) else na.points
        pb = nb.world_vertices() if isinstance(nb, MeshNode) else nb.points
        np.testing.assert_allclose(pa, pb, atol=1e-7)


def test_robot_links_match_fk(transfer) -> None:
    layout = Layout(table_height_m=0.7)
    scene = build_scene(transfer, layout)
    poses = YumiModel.default().fk(transfer.mapping.q_rad)
    for vis in default_visuals():
        node = scene.node(f"robot/{vis.link}")
        expected = layout.T_world_robot() @ poses[vis.link] @ vis.T_link_visual
        np.testing.assert_allclose(node.T_world_node, expected, atol=1e-12)


def test_robot_links_match_yourdfpy(transfer) -> None:
    """An independent URDF implementation places every visual where the scene does."""
    urdf = yourdfpy.URDF.load(str(asset_path("models", "yumi", "yumi.urdf")), load_meshes=False)
    urdf.update_cfg(transfer.mapping.q_rad)
    layout = Layout()
    scene = build_scene(transfer, layout)
    for link_name, link in urdf.link_map.items():
        for visual in link.visuals:
            T = urdf.get_transform(frame_to=link_name, frame_from=urdf.base_link)
            if visual.origin is not None:
                T = T @ visual.origin
            node = scene.node(f"robot/{link_name}")
            np.testing.assert_allclose(node.T_world_node, layout.T_world_robot() @ T, atol=1e-9)


def test_skeleton_lies_on_twin_and_curves_on_arms(transfer) -> None:
    scene = build_scene(transfer)
    joints = scene.node("skeleton/joints").points
    # the twin's segments point along the skeleton's: compare directions in the world
    human = {s: scene.node(f"curves/human/{s}").points for s in SIDES}
    for side in SIDES:
        s, e, w = (joints[j] for j in ARM_JOINTS[side])
        curve = human[side]
        np.testing.assert_allclose(curve[0], s, atol=1e-9)  # curve starts at the (shared) shoulder
        d_twin = curve[-1] - curve[0]
        d_skel = w - s
        cos = d_twin @ d_skel / np.linalg.norm(d_twin) / np.linalg.norm(d_skel)
        assert cos > 0.99  # same pose, the twin's own proportions
        bones = transfer.mapping.robot_arms[side]
        robot_world = _apply(Layout().T_world_robot(), bones)
        samples = scene.node(f"curves/robot/{side}_samples").points
        np.testing.assert_allclose(samples, arm_samples(*robot_world), atol=1e-12)
        np.testing.assert_allclose(scene.node(f"curves/robot/{side}").points[[0, -1]], robot_world[[0, 2]], atol=1e-12)
    bones = scene.node("skeleton/bones").segments()
    expected = [(p, j) for j, p in enumerate(PARENT_INDEX) if p >= 0]
    for seg, (a, b) in zip(bones, expected, strict=True):
        np.testing.assert_allclose(seg, joints[[a, b]])


def test_mirror_and_ground_truth(skeleton) -> None:
    config = MappingConfig(mirror=True)
    tr = Pipeline(config=config).from_skeleton(skeleton)
    scene = build_scene(tr, mirror=True, ground_truth_m=skeleton)
    gt = scene.node("ground_truth/joints").points
    sk = scene.node("skeleton/joints").points
    np.testing.assert_allclose(gt, sk, atol=1e-9)  # the ground truth is drawn like the mapped input
    # reflected input: the skeleton drawn on the twin points where the twin's arm points
    curve = scene.node("curves/human/left").points
    d = curve[-1] - curve[0]
    d_skel = sk[J.LEFT_WRIST] - sk[J.LEFT_SHOULDER]
    assert d @ d_skel / np.linalg.norm(d) / np.linalg.norm(d_skel) > 0.99


def test_hand_set_twin_has_no_skeleton(transfer) -> None:
    tr = Pipeline().from_twin(transfer.mapping.twin)
    scene = build_scene(tr)
    assert not scene.under("skeleton")
    assert len(scene.under("human")) == 18


def test_info_carries_type_ii(transfer) -> None:
    info = build_scene(transfer).info
    assert info["accuracy_type_ii_pct"]["mean"] == pytest.approx(transfer.mapping.accuracy.mean_pct)
    assert info["transfer_id"] == transfer.id


# ---- InMoov and NAO: the chosen robot's twin beside the human twin ------------------------------------------


@pytest.mark.parametrize("robot", ["inmoov", "nao"])
def test_profile_robot_links_match_yourdfpy_and_stand_on_the_floor(robot) -> None:
    """Every visual where an independent URDF implementation puts it at the mapped joints; the robot
    stands on the floor (no table), beside the human twin; its arm curves start at its shoulders."""
    from pose2robot.robots import get_profile
    from pose2robot.viewer.build import T_world_robot
    from pose2robot.viewer.robot_visuals import robot_visuals

    profile = get_profile(robot)
    transfer = Pipeline(robot=robot).from_skeleton(random_skeleton(3))
    scene = build_scene(transfer)
    assert scene.info["robot"] == robot
    urdf = yourdfpy.URDF.load(str(asset_path("models", robot, f"{robot}.urdf")), load_meshes=False)
    urdf.update_cfg(dict(zip(profile.joint_names, transfer.mapping.q_rad, strict=True)))
    T_world = T_world_robot(robot, Layout())
    visuals = robot_visuals(robot)
    assert len(scene.under("robot")) == len(visuals) and not any("table" in n.path for n in scene.under("robot"))
    for vis in visuals:
        T = urdf.get_transform(frame_to=vis.link, frame_from=urdf.base_link) @ vis.T_link_visual
        np.testing.assert_allclose(scene.node(f"robot/{vis.link}").T_world_node, T_world @ T, atol=1e-9)
    lowest = min(float(n.world_vertices()[:, 2].min()) for n in scene.under("robot"))
    assert T_world[2, 3] > 0.0 and lowest == pytest.approx(0.0, abs=1e-9)  # feet (NAO) / pedestal (InMoov) on the floor
    robot_y = np.concatenate([n.world_vertices()[:, 1] for n in scene.under("robot")])
    human_y = np.concatenate([n.world_vertices()[:, 1] for n in scene.under("human")])
    assert robot_y.min() > human_y.max() - 0.3  # beside the human twin (robot's left of it), barely touching
    chest = T_world @ profile.fk(transfer.mapping.q_rad)[profile.chest_link]
    for side in SIDES:
        bones_world = _apply(chest, transfer.mapping.robot_arms[side])
        np.testing.assert_allclose(scene.node(f"curves/robot/{side}").points[[0, -1]], bones_world[[0, 2]], atol=1e-12)
    assert len(scene.under("human")) == 18 and scene.node("skeleton/joints").points.shape == (15, 3)
