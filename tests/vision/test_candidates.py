"""The estimate's person candidates (``PoseEstimate.candidates``): the JSON form, BlazePose's detections on the
committed two-person composite and on the single-person images, and the verdict's ``ambiguous_person`` rule
on them."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pose2robot.pipeline import Pipeline
from pose2robot.verdict import THRESHOLDS, Cause, Thresholds, candidate_features, candidates_rule, skeleton_spill
from pose2robot.vision.blazepose.estimator import BlazePoseEstimator
from pose2robot.vision.estimator import make_estimator
from pose2robot.vision.image_io import read_image
from pose2robot.vision.result import Candidate, PoseEstimate, candidates_from_json
from pose2robot.vision.training.evaluate import _label_box

DATA = Path(__file__).resolve().parents[1] / "data" / "vision"
DOC = json.loads((DATA / "composite_bd.json").read_text())
KP, VIS = np.asarray(DOC["keypoints_2d_px"], float), np.asarray(DOC["visible"], bool)


def _estimate(candidates: tuple[Candidate, ...] = ()) -> PoseEstimate:
    z = np.zeros((15, 3))
    z[:, 2] = np.linspace(0.0, 1.0, 15)
    return PoseEstimate(z, np.zeros((15, 2)), np.ones(15), 0.9, z, "blazepose", candidates=candidates)


def test_candidates_are_optional_in_the_json_and_round_trip() -> None:
    assert "candidates" not in _estimate().to_json() and candidates_from_json(_estimate().to_json()) == ()
    cands = (Candidate(0.91234, (-2.5, 4.0, 141.75, 148.0), True), Candidate(0.5, (160.0, 10.0, 300.0, 150.0)))
    doc = json.loads(json.dumps(_estimate(cands).to_json()))
    assert doc["candidates"][0] == {"score": 0.9123, "box_px": [-2.5, 4.0, 141.75, 148.0], "chosen": True}
    back = candidates_from_json(doc)
    assert [c.chosen for c in back] == [True, False] and back[1] == cands[1]
    assert back[0].score == pytest.approx(0.9123) and back[0].box_px == cands[0].box_px


def test_bad_candidates_are_refused_with_what_is_valid() -> None:
    with pytest.raises(ValueError, match="score in"):
        Candidate(1.5, (0, 0, 1, 1))
    with pytest.raises(ValueError, match="exactly one"):
        _estimate((Candidate(0.9, (0, 0, 1, 1)), Candidate(0.8, (0, 0, 1, 1))))
    with pytest.raises(ValueError, match="box_px"):
        candidates_from_json({"candidates": [{"score": 0.5}]})


@pytest.fixture(scope="module")
def est() -> Iterator[BlazePoseEstimator]:
    with make_estimator("blazepose", threads=1) as e:
        assert isinstance(e, BlazePoseEstimator) and e.first_crop == "detector"
        yield e


@pytest.fixture(scope="module")
def composite() -> np.ndarray:
    return read_image(DATA / "composite_bd.png")


def test_the_composite_reports_both_people_and_marks_the_chosen_one(
    est: BlazePoseEstimator, composite: np.ndarray
) -> None:
    r = est.estimate(composite)
    assert len(r.candidates) >= 2 and sum(c.chosen for c in r.candidates) == 1
    chosen = next(c for c in r.candidates if c.chosen)
    assert chosen.score == max(c.score for c in r.candidates)  # no box: the highest score
    centres = [0.5 * (c.box_px[0] + c.box_px[2]) for c in r.candidates if c.score >= 0.5]
    assert {int(x > composite.shape[1] / 2) for x in centres} == {0, 1}  # one person each side
    inside = np.mean([chosen.box_px[0] <= x <= chosen.box_px[2] for x in r.keypoints_2d_px[:, 0]])
    assert inside > 0.8  # the skeleton is the chosen candidate's
    assert "candidates" in r.to_json()


def test_the_ambiguity_rule_on_the_composite_names_the_scores(est: BlazePoseEstimator, composite: np.ndarray) -> None:
    cands = est.estimate(composite).candidates
    _, ratio, _ = candidate_features(cands)
    # below the runner-up's ratio the rule fires and names the people's scores; a box settles it
    t = Thresholds(max_runner_up_ratio=max(ratio - 0.05, 0.0))
    r = candidates_rule(cands, False, t)
    assert r is not None and r.cause == Cause.AMBIGUOUS_PERSON and r.measured == pytest.approx(ratio)
    top = sorted((c.score for c in cands), reverse=True)
    assert f"{top[0]:.2f} (chosen), {top[1]:.2f}" in r.message and "person box" in r.message
    assert candidates_rule(cands, True, t) is None
    # the shipped threshold (measured: docs/vision.md, "Verdict") against this composite's runner-up
    shipped = THRESHOLDS["blazepose"].max_runner_up_ratio
    assert (candidates_rule(cands, False, THRESHOLDS["blazepose"]) is not None) == (ratio >= shipped)


@pytest.mark.parametrize("person", [0, 1])
def test_a_box_on_one_person_leaves_no_ambiguity(est: BlazePoseEstimator, composite: np.ndarray, person: int) -> None:
    t = Pipeline(est).from_image(composite, box=_label_box(KP[person], VIS[person]))
    assert t.estimate is not None  # candidates: the detector's inside the box's square (none: the finder's crop)
    assert Cause.AMBIGUOUS_PERSON not in [r.cause for r in t.verdict.reasons], t.verdict.explain()


@pytest.mark.parametrize("name", ["person_a", "person_b", "person_c", "person_d"])
def test_single_person_images_are_not_ambiguous(est: BlazePoseEstimator, name: str) -> None:
    t = Pipeline(est).from_image(read_image(DATA / f"{name}.png"))
    assert t.estimate is not None and len(t.estimate.candidates) >= 1
    assert Cause.AMBIGUOUS_PERSON not in [r.cause for r in t.verdict.reasons], t.verdict.explain()


def _load_eval_ambiguity():  # noqa: ANN202
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "scripts" / "eval_ambiguity.py"
    spec = importlib.util.spec_from_file_location("eval_ambiguity", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_eval_ambiguity_flags_as_the_verdict_does() -> None:
    """The measurement script's vectorised rule agrees with ``candidates_rule`` on random candidate pairs."""
    ev = _load_eval_ambiguity()
    rng = np.random.default_rng(3)
    t = Thresholds(max_runner_up_ratio=0.7, max_candidate_overlap=0.4, max_skeleton_spill=0.1)
    rows: dict[str, list[float]] = {"ratio": [], "cover": [], "spill": []}
    expected: dict[bool, list[bool]] = {False: [], True: []}
    for _ in range(200):
        s = rng.uniform(0.2, 1.0, 2)
        b = [(x, 0.0, x + 100.0, 100.0) for x in rng.uniform(0, 150, 2)]
        c = [Candidate(float(s[i]), b[i], i == 0) for i in range(2)]
        kp = rng.uniform(-12.0, 112.0, (15, 2)) + [b[0][0], 0.0]  # around the chosen square, sometimes outside
        _, ratio, cover = candidate_features(c)
        for key, v in zip(rows, (ratio, cover, skeleton_spill(c, kp)), strict=True):
            rows[key].append(v)
        for box_given in (False, True):
            expected[box_given].append(candidates_rule(c, box_given, t, kp) is not None)
    f = {f"x_{k}": np.array(v) for k, v in rows.items()}
    for box_given in (False, True):
        got = ev.flags(f, "x_", box_given, t.max_runner_up_ratio, t.max_candidate_overlap, t.max_skeleton_spill)
        np.testing.assert_array_equal(got, expected[box_given])
    assert 0 < sum(expected[True]) < sum(expected[False]) < 200
