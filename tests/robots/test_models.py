"""The shipped NAO and InMoov models: FK against the reference samples, yourdfpy, limits, home poses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pose2robot.resources import asset_path
from pose2robot.robots import get_profile
from pose2robot.twins.kinematics import KinematicTree
from pose2robot.viewer.robot_visuals import load_visual_mesh, parse_link_visuals

DATA = Path(__file__).resolve().parents[1] / "data"
ROBOTS = ("nao", "inmoov")


def _samples(robot: str) -> list[dict]:
    return json.loads((DATA / f"{robot}_fk_samples.json").read_text())["samples"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_fk_matches_reference_for_every_link(robot: str) -> None:
    tree = KinematicTree.load(asset_path("models", robot, f"{robot}.urdf"))
    samples = _samples(robot)
    assert len(samples) == 21  # zero + 20 random configurations
    worst_m = worst_r = 0.0
    for s in samples:
        poses = tree.fk(s["q_actuated"])
        base_inv = np.linalg.inv(poses["base_link"])
        assert set(s["T_ref_link_3x4"]) == set(tree.links)
        for link, T in s["T_ref_link_3x4"].items():
            ours = (base_inv @ poses[link])[:3]
            ref = np.array(T)
            worst_m = max(worst_m, float(np.abs(ours[:, 3] - ref[:, 3]).max()))
            worst_r = max(worst_r, float(np.abs(ours[:, :3] - ref[:, :3]).max()))
    assert worst_m < 1e-6 and worst_r < 1e-6  # the requirement is 1 mm; the file is rounded to 1e-7


@pytest.mark.parametrize("robot", ROBOTS)
def test_yourdfpy_loads_and_agrees(robot: str) -> None:
    yourdfpy = pytest.importorskip("yourdfpy")
    path = asset_path("models", robot, f"{robot}.urdf")
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    assert urdf.validate()
    tree = KinematicTree.load(path)
    assert tuple(urdf.actuated_joint_names) == tree.joint_names
    q = _samples(robot)[3]["q_actuated"]
    urdf.update_cfg(np.array([q[n] for n in urdf.actuated_joint_names]))
    ours = tree.fk(q)
    for link in ("base_link", tree.links[-1], tree.links[len(tree.links) // 2]):
        np.testing.assert_allclose(urdf.get_transform(link, tree.root), ours[link], atol=1e-9)


def test_inmoov_limits_sorted_velocities_set_home() -> None:
    p = get_profile("inmoov")
    assert np.all(p.lower_rad <= p.upper_rad)
    assert np.all(p.velocity_rad_s > 0)  # the source has 0 everywhere; models/inmoov/README.md states ours
    zero_out = {v.split(" ")[0] for v in p.limit_violations(np.zeros(len(p.joint_names)))}
    assert zero_out == {f"{s}_{j}" for s in "lr" for j in ("shoulder_out_joint", "elbow_flex_joint")}
    assert not p.limit_violations(p.home_rad)
    home = dict(zip(p.joint_names, p.home_rad, strict=True))
    assert np.degrees(home["l_shoulder_out_joint"]) == pytest.approx(5.0)
    assert np.degrees(home["r_shoulder_out_joint"]) == pytest.approx(-5.0)
    assert np.degrees(home["l_elbow_flex_joint"]) == pytest.approx(-15.0)


def test_nao_home_stands_with_level_soles() -> None:
    p = get_profile("nao")
    assert not p.limit_violations(p.home_rad)
    poses = p.fk(p.home_rad)
    torso, l_sole, r_sole = poses["torso"], poses["l_sole"], poses["r_sole"]
    for sole in (l_sole, r_sole):
        assert sole[:3, 2] @ torso[:3, 2] == pytest.approx(1.0, abs=1e-9)  # sole z parallel to torso z
    assert l_sole[2, 3] == pytest.approx(r_sole[2, 3], abs=1e-12) and l_sole[2, 3] < -0.25
    elbows = dict(zip(p.joint_names, np.degrees(p.home_rad), strict=True))
    assert elbows["LElbowRoll"] == pytest.approx(-2.0, abs=0.01) and elbows["RElbowRoll"] == pytest.approx(
        2.0, abs=0.01
    )


@pytest.mark.parametrize("robot", ROBOTS)
def test_project_meshes_load(robot: str) -> None:
    visuals = parse_link_visuals(asset_path("models", robot, f"{robot}.urdf"))
    assert len(visuals) >= 20
    for vis in visuals:
        assert vis.mesh_path.is_file() and "package://" not in str(vis.mesh_path)
        assert len(load_visual_mesh(vis.mesh_path, vis.scale).faces) > 0
