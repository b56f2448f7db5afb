"""The shipped BlazePose weights (opt-in ``--backend blazepose``) on the committed images: golden outputs,
labels, no-person, the CLI, and what the run-time path loads.

Golden data (``golden.json``, section ``"blazepose"``) is regenerated deliberately with
``python tests/vision/make_golden.py --blazepose-only`` after shipping new weights (see its docstring).
Tolerances, as for PoseNet (test_estimator.py): 2D keypoints within 2 px and body-frame joints within 2 cm of
the golden run, person score within 0.05 (thread counts and CPU kernels change float rounding, not answers).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from pose2robot.cli.main import main
from pose2robot.errors import NoPersonDetected
from pose2robot.resources import asset_path
from pose2robot.vision.backend import _Lifecycle
from pose2robot.vision.estimator import BACKENDS, BLAZEPOSE_WEIGHTS_FILE, make_estimator

DATA = Path(__file__).resolve().parents[1] / "data" / "vision"
GOLDEN = json.loads((DATA / "golden.json").read_text())["blazepose"]
KP_TOL_PX, JOINT_TOL_M, SCORE_TOL = 2.0, 0.02, 0.05
#: Median over the golden people of the mean 2D error to the render labels (measured 5.6-8.0 px on three of
#: the 128 px renders, 29 px on person_c, whose pose both backends miss).
LABEL_MEDIAN_TOL_PX = 10.0


def _rgb(name: str) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(DATA / f"{name}.png"), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


@pytest.fixture(scope="module")
def est() -> Iterator[_Lifecycle]:
    with make_estimator("blazepose", threads=1) as e:
        yield e


def test_the_shipped_file_is_found_and_is_the_float16_skeleton() -> None:
    path = asset_path("weights", BLAZEPOSE_WEIGHTS_FILE)
    state = torch.load(path, map_location="cpu", weights_only=False)
    assert state["model_config"]["kind"] == "blazepose_skeleton"
    assert {v.dtype for v in state["model"].values() if v.is_floating_point()} == {torch.float16}
    assert path.stat().st_size < 8 * 2**20
    assert "blazepose" in BACKENDS


@pytest.mark.parametrize("name", sorted(GOLDEN["people"]))
def test_golden_people(est: _Lifecycle, name: str) -> None:
    g = GOLDEN["people"][name]
    if g.get("no_person"):
        with pytest.raises(NoPersonDetected):
            est.estimate(_rgb(name))
        return
    r = est.estimate(_rgb(name))
    assert r.backend == "blazepose"
    np.testing.assert_allclose(r.keypoints_2d_px, g["keypoints_2d_px"], atol=KP_TOL_PX)
    np.testing.assert_allclose(r.joints_body_m, g["joints_body_m"], atol=JOINT_TOL_M)
    assert abs(r.person_score - g["person_score"]) < SCORE_TOL


def test_golden_people_are_near_their_labels() -> None:
    labels = json.loads((DATA / "golden.json").read_text())["people"]
    errors = [
        float(np.linalg.norm(np.subtract(g["keypoints_2d_px"], labels[n]["label_keypoints_2d_px"]), axis=1).mean())
        for n, g in GOLDEN["people"].items()
        if not g.get("no_person")
    ]
    assert len(errors) >= 3, "the golden run must find most people"
    assert float(np.median(errors)) < LABEL_MEDIAN_TOL_PX


@pytest.mark.parametrize("name", sorted(GOLDEN["empty"]))
def test_person_free_images_raise_no_person(est: _Lifecycle, name: str) -> None:
    assert GOLDEN["empty"][name].get("no_person"), "golden data must show no person on person-free images"
    with pytest.raises(NoPersonDetected):
        est.estimate(_rgb(name))


def test_cli_estimate_blazepose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    name = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))
    out = tmp_path / "skeleton.json"
    argv = ["estimate", str(DATA / f"{name}.png"), "--backend", "blazepose", "--json", "--out", str(out)]
    assert main([*argv, "--threads", "1"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    assert printed["units"] == "m" and len(printed["joints"]) == 15
    assert main(["map", "--skeleton", str(out), "--json"]) == 0


def test_cli_empty_image_exit_3(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["estimate", str(DATA / "empty_grey.png"), "--backend", "blazepose", "--threads", "1"]) == 3
    err = capsys.readouterr().err
    assert "no person" in err and "Traceback" not in err
