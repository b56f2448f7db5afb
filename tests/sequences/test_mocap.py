"""BVH take -> 15-joint skeletons: rig detection, definitions, units, axes, handedness, T-pose skip."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.sequences.bvh import parse_bvh
from pose2robot.sequences.mocap import (
    HEAD_TOP_PER_TORSO,
    is_tpose,
    load_mocap,
    mocap_from_bvh,
    rotation_to_z_up,
)
from pose2robot.twins.human.joints import HumanJoint as J

from .synthetic_bvh import BANDAI_NODES, HIPS_Y, bvh_text, column


def convert(text: str, **kw):
    return mocap_from_bvh(*parse_bvh(text), take="synthetic", **kw)


def test_rest_pose_definitions_metres_z_up():
    m = convert(bvh_text())
    p = m.positions_m[0]
    assert m.rig == "bandai_namco" and m.fps == pytest.approx(30)
    # BVH (x, y, z) cm -> project (z, x, y) m; hips at (+-9, 87, 0) cm
    np.testing.assert_allclose(p[J.LEFT_HIP], [0, 0.09, 0.87], atol=1e-9)
    np.testing.assert_allclose(p[J.RIGHT_HIP], [0, -0.09, 0.87], atol=1e-9)
    np.testing.assert_allclose(p[J.PELVIS], [0, 0, 0.87], atol=1e-9)  # midpoint of hips, not Hips root
    np.testing.assert_allclose(p[J.NECK], [0, 0, 1.36], atol=1e-9)
    np.testing.assert_allclose(p[J.LEFT_SHOULDER], [0, 0.18, 1.32], atol=1e-9)  # UpperArm, not collar
    np.testing.assert_allclose(p[J.LEFT_ELBOW], [0, 0.18, 1.04], atol=1e-9)
    np.testing.assert_allclose(p[J.RIGHT_WRIST], [0, -0.18, 0.79], atol=1e-9)
    np.testing.assert_allclose(p[J.LEFT_KNEE], [0, 0.09, 0.47], atol=1e-9)
    np.testing.assert_allclose(p[J.RIGHT_ANKLE], [0, -0.09, 0.07], atol=1e-9)
    # head top: HEAD_TOP_PER_TORSO torso lengths (shoulder line - pelvis = 0.45 m) above the shoulder line
    np.testing.assert_allclose(p[J.HEAD], [0, 0, 1.32 + HEAD_TOP_PER_TORSO * 0.45], atol=1e-9)


def test_head_top_follows_the_head_rotation():
    frames = np.zeros((2, 6 + 3 * (len(BANDAI_NODES) - 1)))
    frames[:, 1] = HIPS_Y
    frames[1, column(BANDAI_NODES, "Head", "X")] = 90  # nod forward: head axis +Y -> +Z (forward)
    p = convert(bvh_text(frames=frames)).positions_m
    head_joint = p[0, J.NECK] + [0, 0, 0.08]
    up, fwd = p[0, J.HEAD] - head_joint, p[1, J.HEAD] - head_joint
    assert up[2] > 0.1 and abs(up[0]) < 1e-9
    np.testing.assert_allclose(fwd, [np.linalg.norm(up), 0, 0], atol=1e-9)


def test_unit_detection_cm_and_m_agree():
    a = convert(bvh_text()).positions_m
    b = convert(bvh_text(scale=0.01)).positions_m
    np.testing.assert_allclose(a, b, atol=1e-9)
    with pytest.raises(InvalidInput, match="fits no unit"):
        convert(bvh_text(scale=5.0))


@pytest.mark.parametrize(("axis", "sign"), list(itertools.product(range(3), (1.0, -1.0))))
def test_up_rotation_is_proper_and_maps_up_to_z(axis, sign):
    r = rotation_to_z_up(axis, sign)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(r @ (sign * np.eye(3)[axis]), [0, 0, 1], atol=1e-12)


def test_walking_take_keeps_left_on_the_left():
    """Walk along +Z_bvh: in the output the person's left hip and shoulder lie on z_up x forward."""
    n = 30
    frames = np.zeros((n, 6 + 3 * (len(BANDAI_NODES) - 1)))
    frames[:, 1] = HIPS_Y
    frames[:, 2] = np.linspace(0, 120, n)  # 1.2 m forward
    frames[:, column(BANDAI_NODES, "UpperLeg_L", "X")] = 25 * np.sin(np.linspace(0, 2 * np.pi, n))
    p = convert(bvh_text(frames=frames)).positions_m
    forward = p[-1, J.PELVIS] - p[0, J.PELVIS]
    forward[2] = 0
    left = np.cross([0, 0, 1], forward / np.linalg.norm(forward))
    assert np.all((p[:, J.LEFT_HIP] - p[:, J.RIGHT_HIP]) @ left > 0.15)
    assert np.all((p[:, J.LEFT_SHOULDER] - p[:, J.RIGHT_SHOULDER]) @ left > 0.3)
    # and a mirrored file (X negated, i.e. a left-handed take) is caught by the same check
    mirrored = [(nm, par, (-x, y, z)) for nm, par, (x, y, z) in BANDAI_NODES]
    q = convert(bvh_text(nodes=mirrored, frames=frames)).positions_m
    assert np.all((q[:, J.LEFT_HIP] - q[:, J.RIGHT_HIP]) @ left < 0)


def test_stride_and_tpose_skip():
    n = 6
    frames = np.zeros((n, 6 + 3 * (len(BANDAI_NODES) - 1)))
    frames[:, 1] = HIPS_Y
    frames[0, column(BANDAI_NODES, "UpperArm_L", "Z")] = 90  # arm down -> +X (out to the left)
    frames[0, column(BANDAI_NODES, "UpperArm_R", "Z")] = -90
    frames[:, 2] = np.arange(n)
    p_all = convert(bvh_text(frames=frames), skip_tpose=False).positions_m
    assert is_tpose(p_all).tolist() == [True] + [False] * (n - 1)
    kept = convert(bvh_text(frames=frames))
    assert len(kept) == n - 1
    np.testing.assert_allclose(kept.positions_m, p_all[1:])
    sub = convert(bvh_text(frames=frames), stride=2)
    np.testing.assert_allclose(sub.positions_m, p_all[1::2])
    assert sub.fps == pytest.approx(15)


def test_segment_lengths_constant_under_motion():
    rng = np.random.default_rng(0)
    frames = rng.uniform(-60, 60, size=(20, 6 + 3 * (len(BANDAI_NODES) - 1)))
    frames[:, :3] = [0, HIPS_Y, 0]
    m = convert(bvh_text(frames=frames), skip_tpose=False)
    lengths = m.segment_lengths_m()
    for key in ("left_shoulder-left_elbow", "left_elbow-left_wrist", "right_hip-right_knee"):
        assert np.ptp(lengths[key]) < 1e-9, key
    assert lengths["left_shoulder-left_elbow"][0] == pytest.approx(0.28)


def test_unknown_rig_and_gzip_file(tmp_path):
    renamed = bvh_text().replace("UpperLeg_L", "Thigh_Left")
    with pytest.raises(InvalidInput, match="match no known rig"):
        convert(renamed)
    import gzip

    path = tmp_path / "take_a.bvh.gz"
    path.write_bytes(gzip.compress(bvh_text().encode()))
    m = load_mocap(path)
    assert m.take == "take_a" and m.source == tmp_path.name and len(m) == 1


def test_classic_cmu_names_use_the_head_end_site():
    rename = {
        "UpperArm": "{s}Arm",
        "LowerArm": "{s}ForeArm",
        "Hand": "{s}Hand",
        "UpperLeg": "{s}UpLeg",
        "LowerLeg": "{s}Leg",
        "Foot": "{s}Foot",
        "Toes": "{s}ToeBase",
        "Shoulder": "{s}Shoulder",
    }

    def classic(name: str | None) -> str | None:
        if name is None or "_" not in name:
            return name
        part, side = name.split("_")
        return rename[part].format(s={"L": "Left", "R": "Right"}[side])

    nodes = [(classic(n), classic(p), off) for n, p, off in BANDAI_NODES]
    m = convert(bvh_text(nodes=nodes, head_end_offset=(0, 20, 0)))
    assert m.rig == "cmu_classic"
    np.testing.assert_allclose(m.positions_m[0, J.HEAD], [0, 0, 1.36 + 0.08 + 0.20], atol=1e-9)
    np.testing.assert_allclose(m.positions_m[0, J.LEFT_SHOULDER], [0, 0.18, 1.32], atol=1e-9)
