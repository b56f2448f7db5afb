"""A transfer's Evaluation against ground truth (type I, joint errors on the twin): known answers and invariances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import InvalidSkeleton
from pose2robot.mapping.accuracy import normalised_samples
from pose2robot.mapping.retarget import MappingConfig
from pose2robot.metrics import skeleton_chest_arms, type_i
from pose2robot.pipeline import Pipeline
from pose2robot.reports.evaluation import evaluate
from pose2robot.twins.human.joints import HumanJoint

from .conftest import moved, twin_pose_skeleton

J = HumanJoint


def _rotate_forearm(p: np.ndarray, side: str, angle_deg: float) -> np.ndarray:
    """Rotate the wrist about the elbow in the plane of upper arm and forearm (bend changes by angle)."""
    s, e, w = (J[f"{side.upper()}_{n}"] for n in ("SHOULDER", "ELBOW", "WRIST"))
    axis = np.cross(p[s] - p[e], p[w] - p[e])
    R = Rotation.from_rotvec(np.radians(angle_deg) * axis / np.linalg.norm(axis)).as_matrix()
    out = p.copy()
    out[w] = p[e] + R @ (p[w] - p[e])
    return out


@pytest.mark.parametrize("seed", range(4))
def test_ground_truth_equal_to_input_gives_perfect_figures(seed) -> None:
    p = twin_pose_skeleton(seed)
    for mirror in (False, True):
        config = MappingConfig(mirror=mirror)
        tr = Pipeline(config=config).from_skeleton(moved(p, seed))
        ev = evaluate(tr, moved(p, seed + 7), config)  # same pose, another frame and scale
        assert ev.type_i.mean_pct == pytest.approx(100.0, abs=1e-6)
        assert ev.type_i.left.mean_position_error_mm == pytest.approx(0.0, abs=1e-6)
        assert ev.skeleton_errors.mpjpe_twin_mm == pytest.approx(0.0, abs=1e-6)
        assert max(ev.skeleton_errors.segment_direction_deg.values()) < 1e-4
        assert max(ev.skeleton_errors.joint_angle_deg.values()) < 1e-4
        # the skeleton is a pose of the twin itself, so the corrected twin reproduces it exactly
        assert ev.twin_errors.mpjpe_twin_mm == pytest.approx(0.0, abs=1e-6)


def test_type_ii_is_the_mappings() -> None:
    tr = Pipeline().from_skeleton(twin_pose_skeleton(1))
    assert evaluate(tr).type_ii is tr.mapping.accuracy
    assert evaluate(tr).type_i is None and evaluate(tr).to_json()["errors_vs_ground_truth"] is None


@pytest.mark.parametrize("angle", [10.0, 30.0, -20.0])
def test_known_forearm_error(angle) -> None:
    p = twin_pose_skeleton(2, 0.3)
    p = _rotate_forearm(p, "left", -60.0)  # bend the elbow clearly: interior angle +- angle stays in (0, 180)
    gt = _rotate_forearm(p, "left", angle)
    ev = evaluate(Pipeline().from_skeleton(p), moved(gt, 3))
    seg = ev.skeleton_errors.segment_direction_deg
    assert seg["left_wrist"] == pytest.approx(abs(angle), abs=1e-6)
    assert max(v for k, v in seg.items() if k != "left_wrist") < 1e-4  # arccos near 1: ~1e-6 deg noise
    ang = ev.skeleton_errors.joint_angle_deg
    assert ang["left_elbow"] == pytest.approx(abs(angle), abs=1e-6)
    assert max(v for k, v in ang.items() if k != "left_elbow") < 1e-4
    pos = ev.skeleton_errors.position_mm
    assert pos["left_wrist"] > 0 and max(v for k, v in pos.items() if k != "left_wrist") < 1e-6
    # type I: right arm untouched, left arm's figure from Eq. 20 on the normalised sample points
    assert ev.type_i.right.accuracy_pct == pytest.approx(100.0, abs=1e-6)
    arms_gt = skeleton_chest_arms(gt)
    arms_twin = ev.transfer.mapping.human_arms_chest
    dist = np.linalg.norm(normalised_samples(arms_gt["left"]) - normalised_samples(arms_twin["left"]), axis=1)
    assert ev.type_i.left.error_pct == pytest.approx(dist.sum() / 30.0 * 100.0)
    assert ev.type_i.left.forearm_direction_error_deg == pytest.approx(abs(angle), abs=1e-4)
    assert 0 < ev.type_i.left.error_pct


def test_larger_error_lower_type_i() -> None:
    p = _rotate_forearm(twin_pose_skeleton(3, 0.3), "right", 50.0)
    tr = Pipeline().from_skeleton(p)
    scores = [
        type_i(_rotate_forearm(p, "right", a), tr.mapping.human_arms_chest).right.accuracy_pct
        for a in (0.0, 10.0, 20.0, 40.0)
    ]
    assert scores[0] == pytest.approx(100.0, abs=1e-6)
    assert scores == sorted(scores, reverse=True) and scores[-1] < scores[1]


def test_mirror_reflects_ground_truth() -> None:
    """With mirror, the person's left arm is read as the twin's right arm: an error put on the ground
    truth's left forearm shows on the right arm of type I."""
    p = _rotate_forearm(twin_pose_skeleton(4, 0.3), "left", 40.0)
    gt = _rotate_forearm(p, "left", 25.0)
    config = MappingConfig(mirror=True)
    ev = evaluate(Pipeline(config=config).from_skeleton(p), gt, config)
    assert ev.type_i.left.accuracy_pct == pytest.approx(100.0, abs=1e-6)
    assert ev.type_i.right.accuracy_pct < 100.0
    assert ev.skeleton_errors.segment_direction_deg["left_wrist"] == pytest.approx(25.0, abs=1e-6)
    assert ev.twin_errors.segment_direction_deg["right_wrist"] == pytest.approx(25.0, abs=1e-6)


def test_json_names_what_is_aligned_to_what() -> None:
    p = twin_pose_skeleton(5)
    gt = p.copy()
    gt[J.HEAD] += [0.0, 0.0, 0.05]
    errs = evaluate(Pipeline().from_skeleton(p), gt).to_json()["errors_vs_ground_truth"]
    assert "twin's total segment length" in errs["alignment"] and "all 15 joints" in errs["alignment"]
    for kind in ("skeleton", "twin"):
        assert errs[kind]["mpjpe_twin_mm"] == pytest.approx(np.mean(list(errs[kind]["position_mm"].values())))
    assert errs["skeleton"]["position_mm"]["head"] > 0 and "mpjpe_mm" not in errs["skeleton"]


def test_bad_ground_truth() -> None:
    tr = Pipeline().from_skeleton(twin_pose_skeleton(0))
    gt = twin_pose_skeleton(0)
    gt[J.LEFT_KNEE] = gt[J.LEFT_HIP]
    with pytest.raises(InvalidSkeleton, match="coincide"):
        evaluate(tr, gt)
