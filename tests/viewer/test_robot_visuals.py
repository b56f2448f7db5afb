"""URDF <visual> parsing: origins, colours, mesh paths; the shipped model's visuals; bad files."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.viewer.robot_visuals import (
    DEFAULT_RGBA,
    default_visuals,
    load_visual_mesh,
    parse_link_visuals,
    robot_visuals,
)

URDF = """<robot name="r">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="base"><visual><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.1"/>
    <geometry><mesh filename="meshes/a.stl" scale="2 2 2"/></geometry><material name="red"/></visual></link>
  <link name="arm"><visual><geometry><mesh filename="b.stl"/></geometry>
    <material name="inline"><color rgba="0 0.5 0 0.5"/></material></visual>
    <visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <link name="bare"><visual><geometry><mesh filename="c.stl"/></geometry></visual></link>
</robot>"""


def test_parse_origins_colours_and_paths(tmp_path) -> None:
    path = tmp_path / "r.urdf"
    path.write_text(URDF)
    base, arm, bare = parse_link_visuals(path)  # the box visual is skipped
    assert (base.link, arm.link, bare.link) == ("base", "arm", "bare")
    expected = np.eye(4)
    expected[:3, :3] = Rotation.from_euler("xyz", [0.3, -0.2, 0.1]).as_matrix()
    expected[:3, 3] = [0.1, 0.2, 0.3]
    np.testing.assert_allclose(base.T_link_visual, expected)
    # URDF rpy is fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)
    rz, ry, rx = (Rotation.from_euler(a, v).as_matrix() for a, v in (("z", 0.1), ("y", -0.2), ("x", 0.3)))
    np.testing.assert_allclose(base.T_link_visual[:3, :3], rz @ ry @ rx, atol=1e-12)
    assert base.mesh_path == (tmp_path / "meshes" / "a.stl").resolve() and base.scale == (2.0, 2.0, 2.0)
    assert base.rgba == (1.0, 0.0, 0.0, 1.0) and arm.rgba == (0.0, 0.5, 0.0, 0.5)
    assert bare.rgba == DEFAULT_RGBA
    np.testing.assert_allclose(arm.T_link_visual, np.eye(4))


@pytest.mark.parametrize(
    "text",
    [
        "<robot",
        '<robot><link name="x"><visual><origin xyz="1 2"/>'
        '<geometry><mesh filename="a.stl"/></geometry></visual></link></robot>',
    ],
)
def test_bad_urdf(tmp_path, text) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(InvalidInput):
        parse_link_visuals(path)


def test_shipped_visuals_load() -> None:
    visuals = default_visuals()
    assert len(visuals) == 21  # body, 2 x (7 links + gripper base + 2 fingers)
    for vis in visuals:
        mesh = load_visual_mesh(vis.mesh_path, vis.scale)
        assert len(mesh.faces) > 0 and mesh.is_watertight


def test_missing_mesh_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="cannot load robot mesh"):
        load_visual_mesh(tmp_path / "nope.stl")


def test_every_robot_has_visuals() -> None:
    assert [(v.link, v.mesh_path) for v in robot_visuals("yumi")] == [(v.link, v.mesh_path) for v in default_visuals()]
    for robot in ("inmoov", "nao"):
        assert {v.link for v in robot_visuals(robot)} >= {"torso_link" if robot == "inmoov" else "torso"}
    with pytest.raises(InvalidInput, match="robot must be one of"):
        robot_visuals("asimo")
