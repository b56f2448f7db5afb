"""One report: JSON fields and numbers, files, self-contained HTML, image inputs, writing."""

from __future__ import annotations

import base64
import io
import json
import re

import numpy as np
import pytest
from PIL import Image

from pose2robot.errors import InvalidInput
from pose2robot.pipeline import Pipeline
from pose2robot.reports.single import build_report, write_report
from pose2robot.vision.image_io import read_image

from .conftest import FakeEstimator, moved, twin_pose_skeleton

IMG_SRC = re.compile(r'<img src="([^"]*)"')


def _check_self_contained(page: str) -> int:
    assert not re.search(r"https?:", page, re.I)
    assert "<script" not in page.lower() and "<link" not in page.lower()
    srcs = IMG_SRC.findall(page)
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))).verify()
    hrefs = re.findall(r'href="([^"]*)"', page)
    assert set(hrefs) <= {"report.json", "scene.html"}
    return len(srcs)


@pytest.fixture(scope="module")
def skeleton():
    return twin_pose_skeleton(6)


def test_skeleton_with_itself_as_ground_truth(skeleton) -> None:
    tr = Pipeline().from_skeleton(moved(skeleton, 1))
    rep = build_report(tr, ground_truth_m=moved(skeleton, 2), source={"skeleton": "pose.json"})
    doc = rep.json
    assert doc["pose2robot_report"] == 1
    assert doc["input"] == {"source": "skeleton", "mirror": False, "skeleton": "pose.json"}
    acc = doc["accuracy"]
    assert acc["type_i"]["mean"] == pytest.approx(100.0, abs=1e-3)
    assert acc["type_ii"]["mean"] == pytest.approx(tr.mapping.accuracy.mean_pct, abs=1e-3)
    assert acc["d"] == 30.0 and acc["arm_length_cm"] == 60.0
    errs = doc["errors_vs_ground_truth"]
    assert errs["skeleton"]["mpjpe_twin_mm"] == pytest.approx(0.0, abs=1e-3)
    assert errs["twin"]["mpjpe_twin_mm"] == pytest.approx(0.0, abs=1e-3)
    assert len(errs["skeleton"]["position_mm"]) == 15  # every joint, the pelvis (0 by construction) too
    assert doc["transfer"]["id"] == tr.id and len(doc["transfer"]["robot"]["joints"]) == 14
    assert set(doc["timings_ms"]) == {"map", "total"}
    rt = doc["report_timings_ms"]
    assert {"evaluate", "scene", "curves_figure", "twins_picture", "scene_html", "html", "total"} <= set(rt)
    assert rt["total"] >= max(v for k, v in rt.items() if k != "total")
    assert set(rep.files) == {"report.json", "report.html", "curves.png", "twins.png", "scene.html"}
    assert json.loads(rep.files["report.json"]) == doc  # what is written is what is returned
    assert _check_self_contained(rep.html) == 2


def test_without_ground_truth(skeleton) -> None:
    rep = build_report(Pipeline().from_skeleton(skeleton), scene_html=False)
    assert rep.json["accuracy"]["type_i"] is None and rep.json["errors_vs_ground_truth"] is None
    assert "scene.html" not in rep.files and "scene.html" not in rep.html
    _check_self_contained(rep.html)


def test_image_transfer(images, skeleton) -> None:
    rgb = read_image(images["person"])
    with FakeEstimator(skeleton) as est:
        tr = Pipeline(est).from_image(rgb)
    rep = build_report(tr, rgb=rgb, ground_truth_m=skeleton, source={"image": "person.png"})
    assert rep.json["input"]["source"] == "image"
    assert {"estimate", "map", "total"} <= set(rep.json["timings_ms"])
    assert rep.json["transfer"]["skeleton"]["backend"] == "fake"
    assert Image.open(io.BytesIO(rep.files["input.png"])).size == (90, 120)
    assert rep.json["errors_vs_ground_truth"]["skeleton"]["mpjpe_twin_mm"] == pytest.approx(0.0, abs=1e-3)
    assert _check_self_contained(rep.html) == 3


def test_write_report(tmp_path, skeleton) -> None:
    rep = build_report(Pipeline().from_skeleton(skeleton), scene_html=False)
    paths = write_report(rep, tmp_path / "out")
    assert sorted(p.name for p in paths) == sorted(rep.files)
    for p in paths:
        assert p.read_bytes() == rep.files[p.name]
        if p.suffix == ".png":
            Image.open(p).verify()
    file = tmp_path / "file"
    file.write_text("x")
    with pytest.raises(InvalidInput, match="is a file"):
        write_report(rep, file)


def test_json_has_no_nan(skeleton) -> None:
    rep = build_report(Pipeline().from_skeleton(skeleton), ground_truth_m=skeleton, scene_html=False)
    text = rep.files["report.json"].decode()
    assert "NaN" not in text and "Infinity" not in text
    assert np.isfinite(rep.json["accuracy"]["type_ii"]["mean"])


def test_hand_set_twin_has_only_twin_errors(skeleton) -> None:
    twin = Pipeline().from_skeleton(skeleton).mapping.twin
    rep = build_report(Pipeline().from_twin(twin), ground_truth_m=moved(skeleton, 5), scene_html=False)
    errs = rep.json["errors_vs_ground_truth"]
    assert errs["skeleton"] is None and errs["twin"]["mpjpe_twin_mm"] == pytest.approx(0.0, abs=1e-3)
    assert rep.json["input"]["source"] == "twin" and "twin mm" in rep.html and "skeleton mm" not in rep.html


def _caption(html_page: str) -> str:
    return html_page.split('alt="human twin and YuMi twin">', 1)[1].split("</td>", 1)[0]


def test_the_twins_caption_names_only_what_the_picture_shows(images, skeleton) -> None:
    """Issue 13 item 16: the caption promised a green ground truth that was not drawn."""
    plain = build_report(Pipeline().from_skeleton(skeleton), scene_html=False)
    assert "blue" in _caption(plain.html) and "green" not in _caption(plain.html)
    with_gt = build_report(Pipeline().from_skeleton(skeleton), ground_truth_m=skeleton, scene_html=False)
    assert "blue" in _caption(with_gt.html) and "green" in _caption(with_gt.html)
    twin = build_report(Pipeline().from_twin(plain.evaluation.transfer.mapping.twin), scene_html=False)
    assert "blue" not in _caption(twin.html) and "green" not in _caption(twin.html)  # no input skeleton


@pytest.mark.parametrize(("mirror", "words"), [(False, "not mirrored"), (True, "left arm drives YuMi's right")])
def test_the_header_says_in_words_how_the_arms_were_mapped(skeleton, mirror, words) -> None:
    """Issue 13 item 16: the header printed ``mirror: False``."""
    from pose2robot.mapping.retarget import MappingConfig

    config = MappingConfig(mirror=mirror)
    rep = build_report(Pipeline(config=config).from_skeleton(skeleton), config, scene_html=False)
    header = rep.html.split("<p>", 1)[1].split("</p>", 1)[0]
    assert words in header and "False" not in header and "True" not in header
    assert rep.json["input"]["mirror"] is mirror  # the JSON keeps the flag


def test_report_output_in_the_repo_is_ignored_by_git() -> None:
    """Issue 13 item 16: ``pose2robot report --out report`` (the docs' example) left untracked files."""
    import shutil
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("not a git checkout")
    done = subprocess.run(["git", "check-ignore", "-q", "report/report.html"], cwd=root, check=False)
    assert done.returncode == 0


def test_hands_section_only_with_hands(skeleton) -> None:
    from pose2robot.twins.human.hands import hand_frame
    from pose2robot.twins.human.skeleton import Skeleton

    w = skeleton[8]  # right wrist
    points = np.array([w + [0.02, 0.03, -0.15], w + [0.0, -0.03, -0.14], w + [0.02, 0.05, -0.06]])
    hand_frame("right", w, points)  # a valid hand
    pipe = Pipeline()
    with_hand = build_report(pipe.from_skeleton(Skeleton(skeleton, {"right": points})), scene_html=False)
    acc = with_hand.json["accuracy"]["type_ii"]
    assert set(acc["hand_direction_error_deg"]) == {"right"} and acc["hand_direction_error_deg"]["right"] < 0.1
    assert "<h2>Hands</h2>" in with_hand.html
    plain = build_report(pipe.from_skeleton(skeleton), scene_html=False)
    assert "hand_direction_error_deg" not in plain.json["accuracy"]["type_ii"] and "<h2>Hands</h2>" not in plain.html
