"""`pose2robot report`: exit codes, files, batch mode (with a stand-in estimator) and the real CNN."""

from __future__ import annotations

import json
import shutil

import pytest

import pose2robot.vision.estimator as estimator_module
from pose2robot.cli.main import main
from pose2robot.resources import asset_root

from .conftest import FakeEstimator, moved, twin_pose_skeleton, write_skeleton


@pytest.fixture
def fake(monkeypatch):
    """make_estimator -> FakeEstimator showing pose 9; records what was built."""
    built = []

    def make(backend="blazepose", weights=None, threads=2):
        est = FakeEstimator(twin_pose_skeleton(9))
        built.append((backend, est))
        return est

    monkeypatch.setattr(estimator_module, "make_estimator", make)
    return built


@pytest.fixture
def files(tmp_path):
    pose = tmp_path / "pose.json"
    write_skeleton(pose, twin_pose_skeleton(9))
    gt = tmp_path / "gt.json"
    write_skeleton(gt, moved(twin_pose_skeleton(9), 2), units="mm")
    two = tmp_path / "two.jsonl"
    two.write_text(pose.read_text() + "\n" + pose.read_text() + "\n")
    bad = tmp_path / "bad.json"
    bad.write_text('{"joints": {"pelvis": [0, 0]}}')
    return {"pose": pose, "gt": gt, "two": two, "bad": bad, "tmp": tmp_path}


def test_skeleton_report(files, capsys) -> None:
    out = files["tmp"] / "rep"
    assert (
        main(["report", "--skeleton", str(files["pose"]), "--ground-truth", str(files["gt"]), "--out", str(out)]) == 0
    )
    doc = json.loads((out / "report.json").read_text())
    assert doc["accuracy"]["type_i"]["mean"] == pytest.approx(100.0, abs=1e-3)
    assert doc["input"]["ground_truth"] == str(files["gt"])
    assert {p.name for p in out.iterdir()} == {"report.json", "report.html", "curves.png", "twins.png", "scene.html"}
    assert "type I 100.00 %" in capsys.readouterr().out


def test_image_report_and_no_person(fake, images, files, capsys) -> None:
    out = files["tmp"] / "img"
    assert main(["report", str(images["person"]), "--out", str(out), "--no-scene"]) == 0
    assert (out / "input.png").exists() and not (out / "scene.html").exists()
    assert fake and all(est.closed for _, est in fake)  # the estimator is closed after use
    assert main(["report", str(images["flat"]), "--out", str(files["tmp"] / "flat")]) == 3
    assert "no person" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["{corrupt}"],  # not an image
        ["{tmp}/missing.png"],  # no such image
        [],  # no input
        ["{person}", "--skeleton", "{pose}"],  # two inputs
        ["--skeleton", "{two}"],  # a report takes one skeleton
        ["--skeleton", "{bad}"],  # bad skeleton
        ["--skeleton", "{pose}", "--ground-truth", "{bad}"],  # bad ground truth
        ["--batch", "{tmp}/missing"],  # no such folder
        ["--batch", "{tmp}", "--skeleton", "{pose}"],  # batch takes no other input
    ],
)
def test_bad_input_exit_2(fake, argv, images, files, capsys) -> None:
    subs = {**{k: str(v) for k, v in images.items()}, **{k: str(v) for k, v in files.items()}}
    code = main(["report"] + [a.format(**subs) for a in argv] + ["--out", str(files["tmp"] / "o")])
    assert code == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def test_out_is_a_file(files) -> None:
    target = files["tmp"] / "afile"
    target.write_text("x")
    assert main(["report", "--skeleton", str(files["pose"]), "--out", str(target)]) == 2


def test_batch_command(fake, images, files, capsys) -> None:
    d = files["tmp"] / "imgs"
    d.mkdir()
    for name in ("person", "flat", "corrupt"):
        shutil.copy(images[name], d / images[name].name)
    shutil.copy(files["gt"], d / "person.json")
    out = files["tmp"] / "batch_out"
    assert main(["report", "--batch", str(d), "--out", str(out)]) == 0
    doc = json.loads((out / "batch.json").read_text())
    assert [r["status"] for r in doc["rows"]] == ["invalid", "no_person", "ok"]
    assert doc["summary"]["means"]["type_i"]["mean"] == pytest.approx(100.0, abs=1e-6)
    captured = capsys.readouterr()
    assert "1 of 3 images transferred" in captured.out
    assert "3/3" in captured.err  # tqdm progress bar


WEIGHTS = asset_root() / "weights" / "posenet.pt"


@pytest.mark.slow
@pytest.mark.skipif(not WEIGHTS.exists(), reason="weights/posenet.pt not shipped in this checkout")
def test_real_estimator_blank_image_is_no_person(images, files) -> None:
    """Our CNN as a real peer: a flat grey image has no person (exit 3), a corrupt one is exit 2."""
    assert main(["report", str(images["flat"]), "--out", str(files["tmp"] / "r")]) == 3
    assert main(["report", str(images["corrupt"]), "--out", str(files["tmp"] / "r")]) == 2


@pytest.mark.parametrize(("robot", "label"), [("inmoov", "InMoov"), ("nao", "NAO")])
def test_report_names_the_chosen_robot(robot, label, files, capsys) -> None:
    import numpy as np

    from pose2robot.robots import get_profile

    profile = get_profile(robot)
    out = files["tmp"] / robot
    assert main(["report", "--skeleton", str(files["pose"]), "--robot", robot, "--out", str(out), "--no-scene"]) == 0
    doc = json.loads((out / "report.json").read_text())
    expected = profile.map_skeleton(twin_pose_skeleton(9))
    assert doc["robot"]["name"] == robot and doc["robot"]["joints"] == len(profile.joint_names)
    assert doc["transfer"]["robot"]["order"] == list(profile.joint_names)
    q = np.array([doc["transfer"]["robot"]["joints"][n] for n in profile.joint_names])
    assert not profile.limit_violations(q, tol_rad=5e-5)  # report.json rounds to 4 decimals
    np.testing.assert_allclose(q, expected.q_rad, atol=5e-5)
    assert doc["accuracy"]["type_ii"]["mean"] == pytest.approx(expected.accuracy.mean_pct, abs=1e-3)
    got = list(doc["robot"]["direction_errors_deg"].values())
    np.testing.assert_allclose(got, expected.direction_errors_deg(), atol=1e-3)
    html = (out / "report.html").read_text()
    assert f"{label} joint targets" in html and f"<b>robot</b>: {label} ({len(profile.joint_names)} joints)" in html
    assert f"human twin and {label} twin" in html and "YuMi" not in html
    assert capsys.readouterr().out.startswith(f"{label}: type II ")
