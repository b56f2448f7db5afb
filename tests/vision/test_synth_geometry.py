"""Synthetic renderer geometry: pinhole camera, rasteriser, capsule bodies, poses on the twin."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pose2robot.errors import InvalidInput
from pose2robot.twins.human.joints import PARENT_INDEX
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.limits import rom_violations
from pose2robot.twins.human.model import HumanTwin
from pose2robot.vision.synth.body import PART_JOINTS, PART_NAMES, capsule_body, unit_capsule
from pose2robot.vision.synth.camera import PinholeCamera, intrinsics, look_at
from pose2robot.vision.synth.poses import (
    random_proportions,
    retarget,
    sample_rom_pose,
    sample_rom_rotations,
    take_is_validation,
)
from pose2robot.vision.synth.raster import Mesh, rasterise
from pose2robot.vision.synth.twin_body import twin_body, twin_part_joints

PART_NAMES_TWIN = tuple(twin_part_joints())
REST = HumanTwin.default().rest_positions_m + np.array([0.0, 0.0, 0.93])


def front_camera(size: int = 128, distance: float = 4.0, focal: float = 150.0) -> PinholeCamera:
    T = look_at(np.array([distance, 0.0, 1.0]), np.array([0.0, 0.0, 0.9]))
    return PinholeCamera(intrinsics(focal, size, size), T, size, size)


@pytest.mark.parametrize("seed", range(5))
def test_look_at_puts_target_on_the_optical_axis(seed):
    rng = np.random.default_rng(seed)
    eye, target = rng.uniform(-5, 5, 3), rng.uniform(-1, 1, 3)
    cam = PinholeCamera(intrinsics(200.0, 160, 120), look_at(eye, target, roll_rad=rng.uniform(-1, 1)), 160, 120)
    np.testing.assert_allclose(cam.position_world, eye, atol=1e-9)
    np.testing.assert_allclose(cam.project(target), [79.5, 59.5], atol=1e-9)
    assert cam.world_to_camera(target)[2] == pytest.approx(np.linalg.norm(target - eye))


def test_projection_formula_and_image_axes():
    cam = front_camera()
    # person's left (+y world) appears on the image's right when the camera faces the person's front
    p_cam = cam.world_to_camera(np.array([[0.0, 0.5, 0.9], [0.0, 0.0, 1.5]]))
    uv = cam.project_camera(p_cam)
    assert uv[0, 0] > 63.5 and uv[1, 1] < 63.5  # left -> right of image, up -> top
    expected = p_cam[:, :2] / p_cam[:, 2:] * 150.0 + 63.5
    np.testing.assert_allclose(uv, expected, atol=1e-12)


def test_camera_validation():
    with pytest.raises(InvalidInput, match="rigid"):
        PinholeCamera(intrinsics(100, 64, 64), np.diag([1.0, 1.0, -1.0, 1.0]), 64, 64)
    with pytest.raises(InvalidInput, match="up vector"):
        look_at(np.zeros(3), np.array([0.0, 0.0, 3.0]))


def box(centre, half) -> Mesh:
    m = trimesh.creation.box(extents=2 * np.asarray(half))
    return Mesh(m.vertices + centre, m.faces)


def test_raster_covers_projection_and_orders_by_depth():
    K = intrinsics(100.0, 64, 64)
    far, near = box([0.0, 0.0, 5.0], [1.0, 1.0, 0.2]), box([0.3, 0.0, 3.0], [0.2, 0.2, 0.2])
    r = rasterise([far, near], K, 64, 64, light_dir_camera=[0, 0, 1])
    # far box front face spans x, y in [-1, 1] at z = 4.8 -> pixels 31.5 +- 20.8
    assert r.mask[12:52, 12:52].all() and not r.mask[:9].any() and not r.mask[:, 54:].any()
    u = int(round(0.3 / 2.8 * 100 + 31.5))
    assert r.part[31, u] == 1 and r.part[31, 20] == 0  # the near box hides the far one where they overlap
    assert r.depth[31, u] < r.depth[31, 20]
    assert r.shade[31, 20] == pytest.approx(1.0)  # face normal -z, light along +z: fully lit


def test_backfaces_are_culled():
    K = intrinsics(100.0, 64, 64)
    tri = np.array([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 1.0, 5.0]])  # normal +z: faces away
    away = rasterise([Mesh(tri, np.array([[0, 1, 2]]))], K, 64, 64, [0, 0, 1])
    toward = rasterise([Mesh(tri, np.array([[0, 2, 1]]))], K, 64, 64, [0, 0, 1])
    assert not away.mask.any()
    # legs of 1 m at 5 m with f = 100 px: area 200 px, plus up to half the 68 px perimeter of edge pixels
    assert 200 <= toward.mask.sum() <= 200 + 34


def test_capsule_meshes_are_closed_and_outward():
    v, f, _ = unit_capsule()
    assert trimesh.Trimesh(v, f, process=False).is_watertight
    parts = capsule_body(REST, 1.75)
    assert [n for n, _, _ in parts] == list(PART_NAMES)
    for name, verts, faces in parts:
        mesh = trimesh.Trimesh(verts, faces, process=False)
        assert mesh.is_watertight and mesh.volume > 0, name


def test_head_top_is_on_the_head_surface():
    verts = dict((n, v) for n, v, _ in capsule_body(REST, 1.75))["head"]
    assert verts[:, 2].max() == pytest.approx(REST[J.HEAD, 2], abs=1e-9)


@pytest.mark.parametrize(("make_body", "table"), [(capsule_body, PART_JOINTS), (twin_body, twin_part_joints())])
def test_silhouette_covers_every_projected_joint(make_body, table):
    cam = front_camera()
    parts = make_body(REST, 1.75)
    names = [n for n, _, _ in parts]
    r = rasterise([Mesh(cam.world_to_camera(v), f) for _, v, f in parts], cam.K, 128, 128, [0, 0, 1])
    uv = np.round(cam.project(REST)).astype(int)
    for j in J:
        u, v = uv[j]
        window = r.part[v - 1 : v + 2, u - 1 : u + 2]
        own = [i for i, n in enumerate(names) if j in table[n]]
        assert np.isin(window, own).any(), j.key


@pytest.mark.parametrize("seed", range(3))
def test_twin_parts_follow_reproportioned_segments(seed):
    rng = np.random.default_rng(seed)
    prop = random_proportions(rng)
    p = retarget(sample_rom_pose(rng), prop.lengths_m)
    parts = {n: v for n, v, _ in twin_body(p, prop.stature_m, thickness=1.2)}
    for part in PART_NAMES_TWIN:
        mesh = trimesh.Trimesh(parts[part], dict((n, f) for n, _, f in twin_body(p, 1.75))[part], process=False)
        assert mesh.is_watertight and mesh.volume > 0, part
    axis = p[J.HEAD] - p[J.NECK]
    reach = (parts["head"] - p[J.NECK]) @ axis / np.linalg.norm(axis)
    assert reach.max() == pytest.approx(np.linalg.norm(axis), rel=1e-6)  # head top on the head surface
    thigh = parts["left_thigh"] - p[J.LEFT_HIP]
    along = thigh @ (p[J.LEFT_KNEE] - p[J.LEFT_HIP]) / np.linalg.norm(p[J.LEFT_KNEE] - p[J.LEFT_HIP])
    assert along.min() < 0 < np.linalg.norm(p[J.LEFT_KNEE] - p[J.LEFT_HIP]) < along.max()


def test_retarget_keeps_directions_and_sets_lengths():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(15, 3))
    lengths = rng.uniform(0.1, 0.5, 15)
    out = retarget(src, lengths)
    for j, parent in enumerate(PARENT_INDEX):
        if parent >= 0:
            d_out, d_src = out[j] - out[parent], src[j] - src[parent]
            assert np.linalg.norm(d_out) == pytest.approx(lengths[j])
            np.testing.assert_allclose(d_out / lengths[j], d_src / np.linalg.norm(d_src), atol=1e-12)


@pytest.mark.parametrize("seed", range(10))
def test_sampled_poses_respect_the_range_of_motion(seed):
    r_local = sample_rom_rotations(np.random.default_rng(seed), amplitude=1.0)
    assert rom_violations(r_local, tol_deg=1e-6) == {}
    p = sample_rom_pose(np.random.default_rng(seed), amplitude=1.0)
    np.testing.assert_allclose(HumanTwin.default().forward_kinematics(r_local)[0], p)
    assert not np.allclose(p, HumanTwin.default().rest_positions_m)


def test_random_proportions_are_plausible():
    rng = np.random.default_rng(1)
    base = HumanTwin.default().segment_lengths_m / 1.75
    for _ in range(50):
        prop = random_proportions(rng)
        assert 1.5 <= prop.stature_m <= 1.95
        ratio = prop.lengths_m[1:] / (base[1:] * prop.stature_m)
        assert np.all((ratio > 0.75) & (ratio < 1.27))
        assert abs(prop.lengths_m[J.LEFT_ELBOW] / prop.lengths_m[J.RIGHT_ELBOW] - 1) < 0.11


def test_validation_split_is_deterministic_and_about_ten_percent():
    names = [f"dataset-1_walk_style{i}_{k:03d}" for i in range(50) for k in range(20)]
    held = [take_is_validation(n) for n in names]
    assert held == [take_is_validation(n) for n in names]
    assert 0.07 < np.mean(held) < 0.13
