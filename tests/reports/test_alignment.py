"""align_to_twin: own body frame, root at the origin, the twin's size; invariant to frame and scale."""

from __future__ import annotations

import numpy as np
import pytest

from pose2robot.errors import InvalidSkeleton
from pose2robot.reports.alignment import align_to_twin, body_frame, total_segment_length
from pose2robot.twins.human.joints import HumanJoint
from pose2robot.twins.human.model import HumanTwin

from .conftest import moved, twin_pose_skeleton

J = HumanJoint


@pytest.mark.parametrize("seed", range(5))
def test_invariant_to_frame_and_scale(seed) -> None:
    p = twin_pose_skeleton(seed)
    np.testing.assert_allclose(align_to_twin(moved(p, seed)), align_to_twin(p), atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_body_frame_root_and_size(seed) -> None:
    a = align_to_twin(moved(twin_pose_skeleton(seed), seed))
    np.testing.assert_allclose(a[J.PELVIS], 0.0, atol=1e-12)
    assert total_segment_length(a) == pytest.approx(HumanTwin.default().segment_lengths_m.sum())
    hips = a[J.LEFT_HIP] - a[J.RIGHT_HIP]
    np.testing.assert_allclose(hips / np.linalg.norm(hips), [0, 1, 0], atol=1e-9)  # y along the hip line
    assert abs(a[J.NECK][0]) < 1e-9 and a[J.NECK][2] > 0  # spine in the y-z plane (with the hips), up
    R = body_frame(moved(twin_pose_skeleton(seed), seed))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_rest_twin_aligns_to_itself() -> None:
    rest = HumanTwin.default().rest_positions_m
    np.testing.assert_allclose(align_to_twin(rest), rest - rest[J.PELVIS], atol=1e-12)


def test_bad_skeleton() -> None:
    p = twin_pose_skeleton(0)
    p[3] = np.nan
    with pytest.raises(InvalidSkeleton):
        align_to_twin(p)
