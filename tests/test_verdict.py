"""The verdict's rules (``pose2robot/verdict.py``), the transfer carrying it and ``deliver`` refusing an
uncertain transfer. Inputs are real skeletons (the human twin's rest pose, 100 CMU motion-capture poses)
and ones made implausible on purpose (a forearm four times too long)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pose2robot.errors import UncertainPose
from pose2robot.pipeline import Pipeline, deliver
from pose2robot.twins.human.anthropometry import Anthropometry
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.joints import HumanJoint as J
from pose2robot.twins.human.skeleton import iter_skeleton_file
from pose2robot.verdict import (
    DEFAULT_THRESHOLDS,
    MAPPED_JOINTS,
    THRESHOLDS,
    Cause,
    Reason,
    Thresholds,
    Verdict,
    box_rule,
    by_hand,
    candidate_features,
    candidates_rule,
    confidence_rule,
    judge,
    person_score_rule,
    robot_rule,
    segment_ratios,
    skeleton_rule,
    skeleton_spill,
    thresholds_for,
)
from pose2robot.vision.result import Candidate

CMU = Path(__file__).resolve().parent / "data" / "mocap_skeletons_cmu.jsonl"


def rest() -> np.ndarray:
    return Anthropometry().rest_positions()


def long_forearm(p: np.ndarray, factor: float = 4.0) -> np.ndarray:
    p = np.array(p, dtype=float)
    p[J.LEFT_WRIST] = p[J.LEFT_ELBOW] + factor * (p[J.LEFT_WRIST] - p[J.LEFT_ELBOW])
    return p


# ---- the rules ------------------------------------------------------------------------------------------
def test_person_score_rule_fires_below_the_threshold_only() -> None:
    t = Thresholds(min_person_score=0.8)
    assert person_score_rule(0.8, t) is None and person_score_rule(0.95, t) is None
    r = person_score_rule(0.62, t)
    assert r is not None and r.cause == Cause.LOW_PERSON_SCORE
    assert (r.measured, r.threshold) == (0.62, 0.8) and "0.620 is below 0.8" in r.message


def test_confidence_rule_reads_only_the_joints_that_move_the_robot() -> None:
    c = np.full(15, 0.9)
    for leg in (J.LEFT_KNEE, J.LEFT_ANKLE, J.RIGHT_KNEE, J.RIGHT_ANKLE, J.PELVIS):
        c[leg] = 0.0  # occluded legs: the robot's arms do not depend on them
    assert confidence_rule(c, Thresholds(min_mean_confidence=0.5)) is None


def test_confidence_rule_names_the_low_joints_lowest_first() -> None:
    c = np.full(15, 0.3)
    c[J.LEFT_WRIST], c[J.RIGHT_ELBOW], c[J.HEAD] = 0.01, 0.05, 0.9
    t = Thresholds(min_mean_confidence=0.35)
    r = confidence_rule(c, t)
    assert r is not None and r.cause == Cause.LOW_CONFIDENCE_JOINTS
    assert r.measured == pytest.approx(np.mean(c[list(MAPPED_JOINTS)])) and r.threshold == 0.35
    assert r.joints[:2] == ("left_wrist", "right_elbow") and "head" not in r.joints
    assert len(r.joints) == 9 and "left_wrist 0.01" in r.message
    assert confidence_rule(c, Thresholds(min_mean_confidence=0.2)) is None


def cands(scores: list[float], boxes: list[tuple[float, float, float, float]] | None = None) -> list[Candidate]:
    """Candidates with these scores (the best one chosen), side by side unless ``boxes`` are given."""
    best = int(np.argmax(scores))
    boxes = boxes or [(200.0 * i, 0.0, 200.0 * i + 100.0, 100.0) for i in range(len(scores))]
    return [Candidate(s, b, i == best) for i, (s, b) in enumerate(zip(scores, boxes, strict=True))]


@pytest.mark.parametrize(
    ("scores", "fires"),
    [(None, False), ([0.99], False), ([0.9, 0.5], False), ([0.5, 0.9], False), ([0.9, 0.85], True),
     ([0.3, 0.95, 0.93], True), ([0.0, 0.0], True)],
)  # fmt: skip
def test_candidates_rule_fires_when_the_runner_up_is_close(scores, fires) -> None:
    r = candidates_rule(None if scores is None else cands(scores), False, Thresholds(max_runner_up_ratio=0.8))
    assert (r is not None) == fires
    if r is not None:
        assert r.cause == Cause.AMBIGUOUS_PERSON and r.measured >= 0.8 and "person box" in r.message
        assert f"{max(scores):.2f} (chosen)" in r.message


def test_a_person_box_settles_a_close_runner_up_but_not_overlapping_bodies() -> None:
    t = Thresholds(max_runner_up_ratio=0.8, max_candidate_overlap=0.5)
    apart = cands([0.9, 0.88])
    assert candidates_rule(apart, False, t) is not None and candidates_rule(apart, True, t) is None
    on_top = cands([0.9, 0.3], [(0.0, 0.0, 100.0, 100.0), (30.0, 0.0, 130.0, 100.0)])  # covers 70 %
    assert candidate_features(on_top) == (0, pytest.approx(0.3 / 0.9), pytest.approx(0.7))
    for box_given in (False, True):
        r = candidates_rule(on_top, box_given, t)
        assert r is not None and r.measured == pytest.approx(0.7) and "70%" in r.message


def test_the_chosen_candidate_is_the_marked_one_not_the_best() -> None:
    c = [Candidate(0.95, (0, 0, 10, 10)), Candidate(0.5, (50, 0, 60, 10), chosen=True)]  # a box chose #1
    k, ratio, _ = candidate_features(c)
    assert k == 1 and ratio == pytest.approx(1.9)
    r = candidates_rule(c, False, Thresholds(max_runner_up_ratio=0.85))
    assert r is not None and "0.50 (chosen), 0.95" in r.message


def test_the_spill_test_measures_joints_outside_the_chosen_square() -> None:
    kp = np.full((15, 2), 50.0)
    c = cands([0.9])
    assert skeleton_spill(c, kp) == 0.0
    kp[J.LEFT_WRIST] = (130.0, 50.0)  # 30 px right of a 100 px square
    assert skeleton_spill(c, kp) == pytest.approx(0.3)
    assert candidates_rule(c, False, Thresholds(max_skeleton_spill=0.5), kp) is None
    r = candidates_rule(c, False, Thresholds(max_skeleton_spill=0.2), kp)
    assert r is not None and r.measured == pytest.approx(0.3) and "1 person found" in r.message
    assert skeleton_spill([], kp) == 0.0


def test_the_rest_pose_has_exactly_the_anthropometric_proportions() -> None:
    np.testing.assert_allclose(segment_ratios(rest()), 1.0, atol=1e-12)
    assert skeleton_rule(rest(), Thresholds(max_segment_ratio=1.0 + 1e-9)) is None


@pytest.mark.parametrize("seed", range(5))
def test_segment_ratios_do_not_depend_on_frame_or_scale(seed) -> None:
    rng = np.random.default_rng(seed)
    p = rest() + rng.normal(0, 0.02, (15, 3))
    moved = 3.7 * p @ Rotation.random(random_state=seed).as_matrix().T + rng.normal(0, 5, 3)
    np.testing.assert_allclose(segment_ratios(moved), segment_ratios(p), rtol=1e-10)


def test_skeleton_rule_names_the_implausible_segment() -> None:
    r = skeleton_rule(long_forearm(rest()), DEFAULT_THRESHOLDS)
    assert r is not None and r.cause == Cause.IMPLAUSIBLE_SKELETON and r.joints == ("left_forearm",)
    assert r.measured > DEFAULT_THRESHOLDS.max_segment_ratio and "left_forearm" in r.message
    short = long_forearm(rest(), 0.1)  # a forearm of a tenth: too short counts as well
    r = skeleton_rule(short, DEFAULT_THRESHOLDS)
    assert r is not None and "left_forearm" in r.joints and r.measured > 5


def test_real_motion_capture_is_plausible_and_reachable() -> None:
    """100 CMU poses of real people: no skeleton rule fires with the thresholds for a skeleton input."""
    count = 0
    pipeline = Pipeline()
    for record in iter_skeleton_file(CMU):
        assert record.skeleton is not None
        assert pipeline.from_skeleton(record.skeleton).verdict.ok, record.where
        count += 1
    assert count == 100


def test_robot_rule_needs_both_saturation_and_a_low_type_ii() -> None:
    t = Thresholds(min_type_ii_pct=50.0)
    assert robot_rule(["yumi_joint_2_l"], 80.0, t) is None  # held at a limit but close to the person
    assert robot_rule([], 10.0, t) is None  # nothing held at a limit
    r = robot_rule(["yumi_joint_2_l", "yumi_joint_3_l"], 31.5, t)
    assert r is not None and r.cause == Cause.ROBOT_UNREACHABLE
    assert r.joints == ("yumi_joint_2_l", "yumi_joint_3_l") and "31.5 %" in r.message


def test_box_rule_compares_the_estimate_with_the_given_box() -> None:
    kp = np.stack([np.linspace(100, 200, 15), np.linspace(50, 400, 15)], axis=1)
    assert box_rule(None, kp) is None
    assert box_rule((90, 40, 210, 410), kp) is None
    r = box_rule((210, 40, 400, 410), kp)  # beside the person
    assert r is not None and r.cause == Cause.BOX_BARELY_OVERLAPS and r.measured == 0.0
    assert set(r.joints) == {JOINT_NAMES[j] for j in MAPPED_JOINTS}
    half = box_rule((90, 40, 150, 410), kp, Thresholds(min_box_inside=0.5))  # the left half of the joints
    inside = np.mean([kp[j, 0] <= 150 for j in MAPPED_JOINTS])
    assert (half is None) == (inside >= 0.5)


# ---- the verdict ----------------------------------------------------------------------------------------
def test_verdict_is_uncertain_iff_it_has_reasons_and_is_frozen() -> None:
    assert Verdict().status == "ok" and Verdict().ok and Verdict().explain() == "ok"
    reason = Reason(Cause.LOW_PERSON_SCORE, 0.4, 0.5, "person score 0.40 is below 0.50")
    v = Verdict((reason,))
    assert v.status == "uncertain" and not v.ok and v.explain() == "uncertain: person score 0.40 is below 0.50"
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.status = "ok"  # type: ignore[misc]
    assert json.loads(json.dumps(v.to_json())) == {
        "status": "uncertain",
        "basis": "estimate",
        "reasons": [{"cause": "low_person_score", "measured": 0.4, "threshold": 0.5,
                     "message": "person score 0.40 is below 0.50"}],
    }  # fmt: skip


def test_judge_collects_every_firing_rule() -> None:
    c = np.full(15, 0.05)
    kp = np.zeros((15, 2))
    v = judge(
        p_m=long_forearm(rest()), saturated=["j"], type_ii_pct=20.0, person_score=0.1, confidence=c,
        keypoints_px=kp, box=(50, 50, 100, 100), candidates=cands([0.9, 0.9], [(0, 0, 10, 10), (0, 0, 10, 10)]),
        thresholds=Thresholds(min_person_score=0.5, min_mean_confidence=0.1, max_candidate_overlap=0.5,
                              max_segment_ratio=1.75),
    )  # fmt: skip
    assert [r.cause for r in v.reasons] == [
        Cause.LOW_PERSON_SCORE, Cause.LOW_CONFIDENCE_JOINTS, Cause.AMBIGUOUS_PERSON, Cause.IMPLAUSIBLE_SKELETON,
        Cause.ROBOT_UNREACHABLE, Cause.BOX_BARELY_OVERLAPS,
    ]  # fmt: skip
    assert v.basis == "estimate"
    ok = judge(p_m=rest(), saturated=[], type_ii_pct=100.0, person_score=0.99, confidence=np.full(15, 0.9))
    assert ok.ok and ok.basis == "estimate"
    assert judge(p_m=rest(), saturated=[], type_ii_pct=100.0).basis == "skeleton"


def test_thresholds_are_checked_and_chosen_per_backend() -> None:
    with pytest.raises(ValueError, match="min_person_score"):
        Thresholds(min_person_score=1.5)
    with pytest.raises(ValueError, match="max_segment_ratio"):
        Thresholds(max_segment_ratio=0.5)
    assert thresholds_for(None) is DEFAULT_THRESHOLDS
    assert thresholds_for("blazepose") is THRESHOLDS["blazepose"] and thresholds_for("some-new") is THRESHOLDS["ours"]
    assert thresholds_for("mediapipe") is THRESHOLDS["blazepose"]


# ---- transfers and delivery -----------------------------------------------------------------------------
class RecordingMover:
    """A robot client that records what it was asked to do (and answers nothing: it must not be called)."""

    def __init__(self) -> None:
        self.moves: list[np.ndarray] = []

    def move_to(self, q_rad: np.ndarray, timeout_s: float | None = None, wait: bool = True):  # noqa: ANN201
        self.moves.append(np.array(q_rad))
        raise AssertionError("move_to was called")


def test_deliver_refuses_an_uncertain_transfer_before_anything_is_sent() -> None:
    transfer = Pipeline().from_skeleton(long_forearm(rest()))
    assert transfer.verdict.status == "uncertain" and transfer.verdict.basis == "skeleton"
    assert transfer.to_json()["verdict"] == transfer.verdict.to_json()
    mover = RecordingMover()
    with pytest.raises(UncertainPose) as caught:
        deliver(transfer, mover)
    assert mover.moves == []
    err = caught.value
    assert err.exit_code == 5 and err.transfer_id == transfer.id
    assert err.reasons == [r.to_json() for r in transfer.verdict.reasons] and "left_forearm" in str(err)
    with pytest.raises(AssertionError, match="move_to was called"):  # confirmed: it goes to the robot
        deliver(transfer, mover, confirm_uncertain=True)
    assert len(mover.moves) == 1


def test_a_hand_set_twin_is_ok_by_construction() -> None:
    from pose2robot.twins.human.manual import set_joints
    from pose2robot.twins.human.model import HumanTwin

    pose = set_joints(HumanTwin.default().rest_pose(), {"left_elbow": {"euler_deg": [0, -160, 0]}})
    transfer = Pipeline().from_twin(pose)
    assert transfer.verdict == by_hand() and transfer.verdict.basis == "hand-set twin"


def test_the_report_carries_the_verdict() -> None:
    from pose2robot.reports.single import build_report

    report = build_report(Pipeline().from_skeleton(long_forearm(rest())), scene_html=False)
    assert report.json["verdict"]["status"] == "uncertain"
    assert "Verdict: uncertain" in report.html and "left_forearm" in report.html
