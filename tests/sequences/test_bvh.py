"""BVH parser and forward kinematics against hand-computed answers (tests/data/chain.bvh)."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidInput
from pose2robot.sequences.bvh import bvh_world_pose, bvh_world_positions, load_bvh, parse_bvh

DATA = Path(__file__).parents[1] / "data"
CHAIN = DATA / "chain.bvh"

# Hand-computed world positions of root, arm, arm/End, leg, leg/End for the 3 frames of chain.bvh
# (Rz90 maps x->y, y->-x; Rx90 maps y->z; composition in channel order, intrinsic).
EXPECTED = np.array(
    [
        [[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, -1, 0], [0, -4, 0]],
        [[10, 20, 30], [10, 21, 30], [8, 21, 30], [11, 20, 30], [14, 20, 30]],
        [[0, 0, 0], [1, 0, 0], [1, 0, 2], [0, -5, 0], [3, -5, 0]],
    ],
    dtype=float,
)


def test_hierarchy_and_channel_layout():
    sk, motion, dt = load_bvh(CHAIN)
    assert sk.names == ("root", "arm", "arm/End", "leg", "leg/End")
    assert sk.parents == (-1, 0, 1, 0, 3)
    assert sk.is_end_site == (False, False, True, False, True)
    assert sk.channel_start == (0, 6, 9, 9, 15)
    assert sk.n_channels == 15 and motion.shape == (3, 15) and dt == pytest.approx(0.04)
    np.testing.assert_allclose(sk.offsets[2], [0, 2, 0])


def test_forward_kinematics_matches_hand_computation():
    sk, motion, _ = load_bvh(CHAIN)
    np.testing.assert_allclose(bvh_world_positions(sk, motion), EXPECTED, atol=1e-9)


def test_channel_order_is_intrinsic_in_listed_order():
    """Swapping the order of the rotation channels (same values) changes the answer as intrinsic Euler."""
    text = CHAIN.read_text().replace(
        "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Xrotation Zrotation Yrotation"
    )
    sk, motion, _ = parse_bvh(text)
    p = bvh_world_positions(sk, motion)
    # frame 2: arm values (90, 90, 0) now mean Rx90 . Rz90: (0,2,0) -> (-2,0,0)
    np.testing.assert_allclose(p[2, 2], [-1, 0, 0], atol=1e-9)


def test_world_rotations_compose_parent_first():
    sk, motion, _ = load_bvh(CHAIN)
    _, rot = bvh_world_pose(sk, motion)
    expected = Rotation.from_euler("Z", 90, degrees=True) * Rotation.from_euler("Y", 90, degrees=True)
    np.testing.assert_allclose(rot[1, 1], expected.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rot.reshape(-1, 3, 3)), 1.0)


def test_interleaved_position_and_rotation_channels():
    text = """HIERARCHY
ROOT r
{
 OFFSET 0 0 0
 CHANNELS 6 Zrotation Xposition Yrotation Yposition Xrotation Zposition
 End Site
 {
  OFFSET 1 0 0
 }
}
MOTION
Frames: 1
Frame Time: 0.1
90 1 0 2 0 3
"""
    sk, motion, _ = parse_bvh(text)
    np.testing.assert_allclose(bvh_world_positions(sk, motion)[0], [[1, 2, 3], [1, 3, 3]], atol=1e-9)


def test_gzip_and_plain_give_the_same(tmp_path):
    gz = tmp_path / "chain.bvh.gz"
    gz.write_bytes(gzip.compress(CHAIN.read_bytes()))
    sk_a, m_a, dt_a = load_bvh(CHAIN)
    sk_b, m_b, dt_b = load_bvh(gz)
    assert sk_a.names == sk_b.names and dt_a == dt_b
    np.testing.assert_array_equal(m_a, m_b)


def test_crlf_and_blank_lines_are_accepted():
    text = CHAIN.read_text().replace("\n", "\r\n\r\n")
    sk, motion, _ = parse_bvh(text)
    np.testing.assert_allclose(bvh_world_positions(sk, motion), EXPECTED, atol=1e-9)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("HIERARCHY", "HIERARCH"), "must start with HIERARCHY"),
        (lambda t: t.replace("3 Zrotation Xrotation Yrotation", "3 Zrotation Xrotation Wrotation"), "line 9"),
        (lambda t: t.replace("OFFSET 1 0 0", "OFFSET 1 0"), "line 8"),
        (lambda t: t.replace("OFFSET 1 0 0", "OFFSET 1 zero 0"), "must be numbers"),
        (lambda t: t.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"), "line 9"),
        (lambda t: t.replace("\t}\n}\nMOTION", "\t}\nMOTION"), "MOTION before the hierarchy is complete"),
        (lambda t: t.replace("Frames: 3", "Frames: 4"), "declares Frames: 4 but has 3"),
        (lambda t: t.replace("Frame Time: 0.04", "Frame Time: -1"), "Frame Time must be > 0"),
        (lambda t: t.replace("90 90 0   0 -5 0", "90 90   0 -5 0"), "motion line 3 of 3"),
        (lambda t: t.replace("0 0 90   0 -1", "0 0 nan   0 -1"), "motion line 2 of 3"),
        (lambda t: t.replace("0 0 90   0 -1", "0 0 x   0 -1"), "motion line 2 of 3"),
        (lambda t: t.split("MOTION")[0], "ends unexpectedly"),
        (lambda t: "", "empty"),
    ],
)
def test_malformed_files_raise_invalid_input_naming_the_problem(edit, message):
    with pytest.raises(InvalidInput, match=message):
        parse_bvh(edit(CHAIN.read_text()))


def test_missing_and_non_bvh_files(tmp_path):
    with pytest.raises(InvalidInput, match="does not exist"):
        load_bvh(tmp_path / "nope.bvh")
    bad = tmp_path / "bad.bvh.gz"
    bad.write_bytes(b"\x1f\x8b not really gzip")
    with pytest.raises(InvalidInput, match="cannot be read"):
        load_bvh(bad)


def test_motion_shape_is_checked():
    sk, motion, _ = load_bvh(CHAIN)
    with pytest.raises(InvalidInput, match=r"\(frames, 15\)"):
        bvh_world_positions(sk, motion[:, :-1])
