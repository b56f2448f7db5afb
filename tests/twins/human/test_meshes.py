"""Human twin meshes: one per segment, stored as files equal to what the build script generates; posing
moves each part rigidly with its segment; the posed mesh exports and reloads."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from pose2robot.resources import asset_path
from pose2robot.twins.human.anthropometry import Anthropometry
from pose2robot.twins.human.correction import correct_twin
from pose2robot.twins.human.joints import PARENT, HumanJoint
from pose2robot.twins.human.meshes import (
    build_part_meshes,
    load_part_meshes,
    part_specs,
    pose_meshes,
    posed_mesh,
    posed_segment_meshes,
)
from pose2robot.twins.human.model import HumanTwin, TwinPose

REPO = Path(__file__).resolve().parents[3]
SHIPPED = asset_path("models", "human_twin")
J = HumanJoint
#: Parts that sit on a segment between two joints (capsules), with that segment's end joint.
LIMB_PARTS = {
    f"{s}_{part}": J[f"{s.upper()}_{joint}"]
    for s in ("left", "right")
    for part, joint in (
        ("upper_arm", "ELBOW"),
        ("forearm", "WRIST"),
        ("thigh", "KNEE"),
        ("shank", "ANKLE"),
        ("clavicle", "SHOULDER"),
    )
}


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("human_twin")
    subprocess.run(
        [sys.executable, str(REPO / "scripts" / "build_human_twin.py"), "--out", str(out)],
        cwd=REPO,
        check=True,
        capture_output=True,
        timeout=120,
    )
    return out


def test_committed_files_equal_the_build_script_output(rebuilt: Path) -> None:
    shipped = sorted(p.relative_to(SHIPPED) for p in SHIPPED.rglob("*") if p.is_file())
    built = sorted(p.relative_to(rebuilt) for p in rebuilt.rglob("*") if p.is_file())
    assert shipped == built
    for rel in shipped:
        assert (SHIPPED / rel).read_bytes() == (rebuilt / rel).read_bytes(), f"{rel} differs from a rebuild"


def test_one_mesh_file_per_segment() -> None:
    carriers = {spec.carrier for spec in part_specs()}
    assert carriers == set(HumanJoint) - {J.PELVIS}  # every segment carries at least one part
    twin_json = json.loads((SHIPPED / "twin.json").read_text())
    assert [p["name"] for p in twin_json["parts"]] == [s.name for s in part_specs()]
    for spec in part_specs():
        path = SHIPPED / "meshes" / f"{spec.name}.stl"
        assert path.is_file()
        mesh = trimesh.load(path, force="mesh")
        assert len(mesh.faces) >= 12 and np.all(np.isfinite(mesh.vertices))
        assert mesh.volume > 0


def test_shipped_meshes_equal_generated_geometry() -> None:
    built = build_part_meshes()
    shipped = load_part_meshes()
    assert set(built) == set(shipped)
    for name, mesh in built.items():
        # STL stores float32 and unmerged triangles: compare the triangle soup
        assert np.allclose(
            np.sort(shipped[name].triangles.reshape(-1, 9), axis=0),
            np.sort(mesh.triangles.reshape(-1, 9), axis=0),
            atol=1e-6,
        ), name


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def _random_pose(seed: int, stature: float = 1.75) -> TwinPose:
    rng = np.random.default_rng(seed)
    r = Rotation.from_rotvec(rng.normal(size=(15, 3)) * 0.8).as_matrix()
    return TwinPose(HumanTwin(Anthropometry(stature)), r, rng.normal(size=3))


@pytest.mark.parametrize(("seed", "stature"), [(0, 1.75), (1, 1.5), (2, 2.0)])
def test_limb_meshes_follow_their_segments(seed: int, stature: float) -> None:
    """Each capsule stays around its posed segment: every vertex within ~its radius of the segment, and the
    capsule's axis runs along the segment (both end joints are close to some vertex)."""
    pose = _random_pose(seed, stature)
    parts = dict(pose_meshes(pose))
    for name, end in LIMB_PARTS.items():
        a, b = pose.p_m[PARENT[end]], pose.p_m[end]
        v = parts[name].vertices
        dist = _segment_distance(v, a, b)
        radius = dist.max()
        assert radius < 0.06 * stature, name
        for joint_pos in (a, b):
            assert np.linalg.norm(v - joint_pos, axis=1).min() < 1.2 * radius, name


@pytest.mark.parametrize("seed", range(3))
def test_parts_move_rigidly_with_their_carrier(seed: int) -> None:
    pose = _random_pose(seed)
    rest = dict(pose_meshes(HumanTwin.default().rest_pose()))
    moved = dict(pose_meshes(pose))
    rest_p = HumanTwin.default().rest_positions_m
    for spec in part_specs():
        anchor = PARENT[spec.carrier]
        expected = (rest[spec.name].vertices - rest_p[anchor]) @ pose.g[spec.carrier].T + pose.p_m[anchor]
        assert np.allclose(moved[spec.name].vertices, expected, atol=1e-9), spec.name


def test_posed_mesh_of_a_skeleton_and_export(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    skeleton = HumanTwin.default().rest_positions_m * 3.0 @ Rotation.random(random_state=rng).as_matrix().T
    parts = posed_segment_meshes(HumanTwin.default(), skeleton)
    assert [name for name, _ in parts] == [s.name for s in part_specs()]
    whole = posed_mesh(correct_twin(skeleton))
    assert len(whole.vertices) == sum(len(m.vertices) for _, m in parts)
    for suffix in ("stl", "ply", "glb"):
        path = tmp_path / f"twin.{suffix}"
        whole.export(path)
        back = trimesh.load(path, force="mesh")
        assert len(back.faces) == len(whole.faces)
        assert np.allclose(back.bounds, whole.bounds, atol=1e-5)
    # the twin keeps its own size: a 3x skeleton gives a normal-sized twin
    assert np.ptp(whole.vertices, axis=0).max() < 2.0
