"""Batch report: one row per image (no person / unreadable rows, not crashes), means, HTML table."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest

from pose2robot.errors import InvalidInput
from pose2robot.pipeline import Pipeline
from pose2robot.reports.batch import list_images, run_batch, summarise

from .conftest import FakeEstimator, moved, twin_pose_skeleton, write_skeleton


@pytest.fixture
def folder(tmp_path, images):
    """a_person.png (+ ground truth = the estimate's pose, in mm and another frame), b_person.png (no
    ground truth), c_flat.png (no person), d_corrupt.jpg, e_person.png with a broken ground truth."""
    d = tmp_path / "batch"
    d.mkdir()
    shutil.copy(images["person"], d / "a_person.png")
    write_skeleton(d / "a_person.json", moved(twin_pose_skeleton(8), 4), units="mm")
    shutil.copy(images["person"], d / "b_person.png")
    shutil.copy(images["flat"], d / "c_flat.png")
    shutil.copy(images["corrupt"], d / "d_corrupt.jpg")
    shutil.copy(images["person"], d / "e_person.png")
    (d / "e_person.json").write_text('{"joints": {}}')
    (d / "notes.txt").write_text("not an image")
    return d


def test_rows_and_means(folder, tmp_path) -> None:
    with FakeEstimator(twin_pose_skeleton(8)) as est:
        doc = run_batch(folder, tmp_path / "out", Pipeline(est), progress=False)
    rows = {r["image"]: r for r in doc["rows"]}
    assert list(rows) == ["a_person.png", "b_person.png", "c_flat.png", "d_corrupt.jpg", "e_person.png"]
    assert [r["status"] for r in rows.values()] == ["ok", "ok", "no_person", "invalid", "invalid"]
    assert "no person" in rows["c_flat.png"]["message"]
    assert "not an image" in rows["d_corrupt.jpg"]["message"]
    assert "missing joint" in rows["e_person.png"]["message"]
    a, b = rows["a_person.png"], rows["b_person.png"]
    assert a["ground_truth"] == "a_person.json" and b["ground_truth"] is None
    assert a["type_i"]["mean"] == pytest.approx(100.0, abs=1e-6)  # ground truth = the estimated pose
    assert a["mpjpe_twin_mm"]["skeleton"] == pytest.approx(0.0, abs=1e-6)
    assert b["type_i"] is None and b["mpjpe_twin_mm"] is None
    assert a["type_ii"] == b["type_ii"] and set(a["timings_ms"]) == {"estimate", "map", "total"}
    s = doc["summary"]
    assert (s["images"], s["ok"], s["no_person"], s["invalid"]) == (5, 2, 1, 2)
    m = s["means"]
    assert m["type_i"]["mean"] == pytest.approx(100.0, abs=1e-6)  # only the row that has it
    assert m["type_ii"]["mean"] == pytest.approx(np.mean([a["type_ii"]["mean"], b["type_ii"]["mean"]]))
    totals = [a["timings_ms"]["total"], b["timings_ms"]["total"]]
    assert m["timings_ms"]["total"] == pytest.approx(np.mean(totals))
    assert json.loads((tmp_path / "out" / "batch.json").read_text()) == doc


def test_html_table(folder, tmp_path) -> None:
    with FakeEstimator(twin_pose_skeleton(8)) as est:
        run_batch(folder, tmp_path / "out", Pipeline(est), progress=False)
    page = (tmp_path / "out" / "batch.html").read_text()
    assert not re.search(r"https?:", page) and "<script" not in page
    assert page.count("<tr") == 1 + 5 + 1  # header, one row per image, means
    assert "mean over 2 of 5 images" in page and "no_person" in page and "invalid" in page
    # thumbnails for every decodable image, twin pictures for the transferred ones
    assert page.count('alt="twins"') == 2 and page.count("data:image/png;base64,") == 4 + 2


def test_per_image_reports(folder, tmp_path) -> None:
    with FakeEstimator(twin_pose_skeleton(8)) as est:
        run_batch(folder, tmp_path / "out", Pipeline(est), progress=False, per_image=True)
    for stem in ("a_person", "b_person"):
        assert (tmp_path / "out" / stem / "report.json").exists()
    assert not (tmp_path / "out" / "c_flat").exists()


def test_summarise_empty_figures() -> None:
    s = summarise([{"status": "no_person", "type_i": None, "type_ii": None, "mpjpe_twin_mm": None, "timings_ms": None}])
    assert s["ok"] == 0 and s["means"]["type_ii"]["mean"] is None


def test_bad_folders(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="not a folder"):
        list_images(tmp_path / "missing")
    (tmp_path / "x.txt").write_text("x")
    with pytest.raises(InvalidInput, match="no images"):
        list_images(tmp_path)
