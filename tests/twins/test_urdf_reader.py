"""The shared URDF reader: joints (origin, axis, type, limits, mimic), visuals, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.twins.urdf import parse_urdf

URDF = """<robot name="r">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.1"/><axis xyz="0 0 2"/>
    <limit lower="0.5" upper="-0.5" velocity="1.5" effort="3"/></joint>
  <joint name="j2" type="continuous"><parent link="a"/><child link="b"/>
    <mimic joint="j1" multiplier="-0.5" offset="0.1"/></joint>
  <joint name="f" type="fixed"><parent link="b"/><child link="c"/></joint>
  <transmission name="t"><joint name="j1"><hardwareInterface>x</hardwareInterface></joint></transmission>
</robot>"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "r.urdf"
    path.write_text(text)
    return path


def test_joints_as_written(tmp_path: Path) -> None:
    robot = parse_urdf(_write(tmp_path, URDF))
    assert robot.name == "r" and robot.links == ("base", "a", "b", "c") and robot.root == "base"
    assert [j.name for j in robot.joints] == ["j1", "j2", "f"]  # the <transmission>'s <joint> is not a joint
    j1, j2, f = robot.joints
    expected = np.eye(4)
    expected[:3, :3] = Rotation.from_euler("z", 0.1).as_matrix() @ Rotation.from_euler("y", -0.2).as_matrix()
    expected[:3, :3] = expected[:3, :3] @ Rotation.from_euler("x", 0.3).as_matrix()
    expected[:3, 3] = [0.1, 0.2, 0.3]
    np.testing.assert_allclose(j1.origin, expected, atol=1e-12)
    np.testing.assert_allclose(j1.axis, [0, 0, 1])  # normalised
    assert (j1.lower, j1.upper, j1.velocity, j1.effort) == (0.5, -0.5, 1.5, 3.0)  # stored as written
    assert j2.type == "continuous" and j2.lower is None and j2.velocity is None
    assert j2.mimic is not None and (j2.mimic.joint, j2.mimic.multiplier, j2.mimic.offset) == ("j1", -0.5, 0.1)
    np.testing.assert_allclose(j2.axis, [1, 0, 0])  # URDF default axis
    assert f.type == "fixed" and np.array_equal(f.origin, np.eye(4))
    assert robot.joint("j2") is j2
    with pytest.raises(InvalidInput, match="no joint named 'x'"):
        robot.joint("x")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace('xyz="0.1 0.2 0.3"', 'xyz="0.1 0.2"'), "expected 3 finite numbers"),
        (lambda t: t.replace('xyz="0.1 0.2 0.3"', 'xyz="0.1 x 0.3"'), "not a list of numbers"),
        (lambda t: t.replace('<axis xyz="0 0 2"/>', '<axis xyz="0 0 0"/>'), "zero length"),
        (lambda t: t.replace('velocity="1.5"', 'velocity="fast"'), "velocity='fast' is not a number"),
        (lambda t: t.replace('<parent link="a"/>', ""), "lacks <parent"),
        (lambda t: t.replace("</robot>", ""), "cannot read URDF"),
        (lambda t: t.replace("<robot", "<robt").replace("</robot>", "</robt>"), "expected <robot>"),
    ],
)
def test_bad_files(tmp_path: Path, edit, message: str) -> None:
    edited = edit(URDF)
    assert edited != URDF
    with pytest.raises(InvalidInput, match=message):
        parse_urdf(_write(tmp_path, edited))


def test_two_roots_refused(tmp_path: Path) -> None:
    robot = parse_urdf(_write(tmp_path, URDF.replace('<link name="c"/>', '<link name="c"/><link name="d"/>')))
    with pytest.raises(InvalidInput, match="exactly one root"):
        _ = robot.root
