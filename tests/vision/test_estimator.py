"""The shipped weights on committed images: golden outputs (stated tolerances), labels, no-person, API.

Golden data is regenerated deliberately with ``python tests/vision/make_golden.py`` (see its docstring).
Tolerances: 2D keypoints within 2 px and body-frame joints within 2 cm of the golden run, person score
within 0.05 (float rounding and BLAS differences stay far below these). Capability, against the render
labels: each detected person's median 2D error is under 20 % of its keypoint box size.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pose2robot.errors import InvalidImage, InvalidInput, NoPersonDetected, Pose2RobotError
from pose2robot.twins.human.joints import JOINT_NAMES
from pose2robot.twins.human.skeleton import parse_skeleton_json
from pose2robot.vision.estimator import PoseEstimator, make_estimator

DATA = Path(__file__).resolve().parents[1] / "data" / "vision"
GOLDEN = json.loads((DATA / "golden.json").read_text())
KP_TOL_PX, JOINT_TOL_M, SCORE_TOL = 2.0, 0.02, 0.05


def _rgb(name: str) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(DATA / f"{name}.png")), cv2.COLOR_BGR2RGB)


@pytest.fixture(scope="module")
def est() -> PoseEstimator:
    with PoseEstimator(threads=1) as e:
        yield e


@pytest.mark.parametrize("name", sorted(GOLDEN["people"]))
def test_golden_people(est: PoseEstimator, name: str) -> None:
    g = GOLDEN["people"][name]
    if g.get("no_person"):
        with pytest.raises(NoPersonDetected):
            est.estimate(_rgb(name))
        return
    r = est.estimate(_rgb(name))
    np.testing.assert_allclose(r.keypoints_2d_px, g["keypoints_2d_px"], atol=KP_TOL_PX)
    np.testing.assert_allclose(r.joints_body_m, g["joints_body_m"], atol=JOINT_TOL_M)
    assert abs(r.person_score - g["person_score"]) < SCORE_TOL
    label = np.array(g["label_keypoints_2d_px"])
    size = np.ptp(label, axis=0).max()
    assert np.median(np.linalg.norm(r.keypoints_2d_px - label, axis=1)) < 0.2 * size


def test_most_golden_people_are_found() -> None:
    found = [not g.get("no_person") for g in GOLDEN["people"].values()]
    assert sum(found) >= len(found) - 1


@pytest.mark.parametrize("name", sorted(GOLDEN["empty"]))
def test_person_free_images_raise_no_person(est: PoseEstimator, name: str) -> None:
    assert GOLDEN["empty"][name].get("no_person"), "golden data must show no person on person-free images"
    with pytest.raises(NoPersonDetected, match="no person"):
        est.estimate(_rgb(name))


def test_result_json_is_a_valid_skeleton(est: PoseEstimator) -> None:
    name = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))
    doc = est.estimate(_rgb(name)).to_json()
    assert set(doc["joints"]) == set(JOINT_NAMES) and doc["units"] == "m"
    assert all(0.0 <= c <= 1.0 for c in doc["confidence"].values())
    p = parse_skeleton_json(json.loads(json.dumps(doc)))
    np.testing.assert_allclose(p[0], 0.0, atol=1e-9)  # pelvis at the body-frame origin
    assert p[1][2] > 0.2 and abs(p[1][0]) < 1e-4  # the spine in the body y-z plane, up
    hips = p[9] - p[12]  # left hip - right hip: along body y (docs/conventions.md)
    assert hips[1] > 0 and abs(hips[0]) < 1e-4 and abs(hips[2]) < 1e-4


@pytest.mark.parametrize(
    "bad", [np.zeros((8, 8, 3), np.uint8), np.zeros((64, 64), np.uint8), np.zeros((64, 64, 3), np.float64)]
)
def test_bad_arrays_are_invalid_images(est: PoseEstimator, bad: np.ndarray) -> None:
    with pytest.raises(InvalidImage):
        est.estimate(bad)


def test_closed_estimator_refuses() -> None:
    with make_estimator("ours", threads=1) as e:
        pass
    with pytest.raises(Pose2RobotError, match="closed"):
        e.estimate(_rgb("empty_grey"))


def test_unknown_backend() -> None:
    with pytest.raises(ValueError, match="unknown backend"):
        make_estimator("openpose")


def test_a_shipped_finder_runs_the_first_pass(tmp_path: Path) -> None:
    """A weights file with a ``finder`` uses it for the whole-image pass (and only there)."""
    import torch

    from pose2robot.resources import asset_path
    from pose2robot.vision.runtime import weights_parts

    state = torch.load(asset_path("weights", "posenet.pt"), weights_only=False)
    single = {k: v for k, v in state.items() if k not in ("finder", "lifter")}  # the refine network alone
    torch.save(single, tmp_path / "single.pt")
    blind = {**single, "model": dict(single["model"])}
    blind["model"]["person_head.bias"] = torch.tensor([-50.0])  # a network that never sees a person
    torch.save(blind, tmp_path / "blind.pt")
    torch.save({**single, "finder": blind}, tmp_path / "with_finder.pt")
    assert weights_parts(tmp_path / "with_finder.pt") == {"finder"} and not weights_parts(tmp_path / "single.pt")
    name = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))
    with PoseEstimator(tmp_path / "with_finder.pt", threads=1) as e:
        with pytest.raises(NoPersonDetected, match="no person found"):
            e.estimate(_rgb(name))
    torch.save({**blind, "finder": single}, tmp_path / "blind_refiner.pt")
    with PoseEstimator(tmp_path / "blind_refiner.pt", threads=1) as e:
        with pytest.raises(NoPersonDetected, match="no person confirmed"):  # passes find, fails the refine score
            e.estimate(_rgb(name))


def test_finder_may_use_a_smaller_input_size(tmp_path: Path) -> None:
    """The finder runs on its own input size (here 96 px), the refine pass on the refine network's."""
    import torch

    from pose2robot.resources import asset_path

    state = torch.load(asset_path("weights", "posenet.pt"), weights_only=False)
    finder = state.get("finder", state)
    state["finder"] = {**finder, "model_config": {**finder["model_config"], "input_size": 96}}
    torch.save(state, tmp_path / "finder96.pt")
    name = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))
    with PoseEstimator(tmp_path / "finder96.pt", threads=1) as e:
        seen = []
        for runner in (e._finder, e._runner):
            run = runner.run
            runner.run = lambda crops, run=run: seen.append(crops.shape[1:3]) or run(crops)
        res = e.estimate(_rgb(name))
    assert seen == [(96, 96), (128, 128)]
    h, w = _rgb(name).shape[:2]
    assert np.all((res.keypoints_2d_px >= -0.5 * w) & (res.keypoints_2d_px <= 1.5 * max(h, w)))


def _label_box(name: str) -> tuple[float, float, float, float]:
    label = np.array(GOLDEN["people"][name]["label_keypoints_2d_px"])
    (x0, y0), (x1, y1) = label.min(axis=0), label.max(axis=0)
    return float(x0), float(y0), float(x1), float(y1)


def test_a_given_box_skips_the_find_pass(est: PoseEstimator) -> None:
    """With the person's box, only the refine pass runs, on a crop around that box."""
    name = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))
    calls = []
    finder_run = est._finder.run
    est._finder.run = lambda crops: calls.append("finder") or finder_run(crops)
    try:
        r = est.estimate(_rgb(name), box=_label_box(name))
    finally:
        del est._finder.run
    assert calls == [] or est._finder is est._runner and calls == ["finder"]  # one network: the refine pass
    label = np.array(GOLDEN["people"][name]["label_keypoints_2d_px"])
    assert np.median(np.linalg.norm(r.keypoints_2d_px - label, axis=1)) < 0.2 * np.ptp(label, axis=0).max()
    assert 0.5 <= r.person_score <= 1.0


@pytest.mark.parametrize(
    "box, match",
    [
        ((10, 10, 50), "got"),
        ((10, 10, float("nan"), 50), "got"),
        ((50, 10, 10, 60), "x0 < x1"),
        ((10, 10, 13, 14), "at least 8 px"),
        ((-100, -100, -10, -10), "outside the image"),
        ("10,10,50,50", "got"),
    ],
)
def test_bad_boxes_are_invalid_input(est: PoseEstimator, box: object, match: str) -> None:
    name = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))
    with pytest.raises(InvalidInput, match=match):
        est.estimate(_rgb(name), box=box)


def test_crop_scale_comes_from_the_weights_unless_given(tmp_path: Path) -> None:
    import torch

    from pose2robot.resources import asset_path
    from pose2robot.vision.backend import CROP_SCALE

    state = torch.load(asset_path("weights", "posenet.pt"), weights_only=False)
    bare = {k: v for k, v in state.items() if k not in ("finder", "lifter", "crop_scale")}
    torch.save(bare, tmp_path / "bare.pt")
    torch.save({**bare, "crop_scale": 1.8}, tmp_path / "scaled.pt")
    with PoseEstimator(tmp_path / "bare.pt") as a, PoseEstimator(tmp_path / "scaled.pt") as b:
        assert a.crop_scale == CROP_SCALE and b.crop_scale == 1.8
    with PoseEstimator(tmp_path / "scaled.pt", crop_scale=1.3) as c:
        assert c.crop_scale == 1.3
