"""``pose2robot estimate``: JSON out, feeds ``pose2robot map --skeleton``; exit codes 2 and 3.

The first test runs the default backend (BlazePose); the others pin PoseNet (``POSENET``), whose start is
several seconds shorter (BlazePose's exit 3 is in test_blazepose_golden.py)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from pose2robot.cli.main import main

DATA = Path(__file__).resolve().parents[1] / "data" / "vision"
POSENET = ("--backend", "posenet")
GOLDEN = json.loads((DATA / "golden.json").read_text())
PERSON = next(n for n, g in GOLDEN["people"].items() if not g.get("no_person"))


def test_estimate_json_feeds_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "skeleton.json"
    assert main(["estimate", str(DATA / f"{PERSON}.png"), "--json", "--out", str(out), "--threads", "1"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    assert printed["units"] == "m" and len(printed["joints"]) == 15 and printed["backend"] == "blazepose"
    assert main(["map", "--skeleton", str(out), "--json"]) == 0


def test_no_person_exit_3(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["estimate", str(DATA / "empty_grey.png"), "--threads", "1", *POSENET]) == 3
    assert "no person" in capsys.readouterr().err


@pytest.mark.parametrize("content", [b"", b"not an image", b"\x89PNG\r\n\x1a\n garbage"])
def test_bad_files_exit_2(tmp_path: Path, content: bytes, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.png"
    path.write_bytes(content)
    assert main(["estimate", str(path), "--threads", "1"]) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def test_missing_file_and_truncated_png(tmp_path: Path) -> None:
    assert main(["estimate", str(tmp_path / "missing.jpg")]) == 2
    src = (DATA / f"{PERSON}.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(src[: len(src) // 3])
    assert main(["estimate", str(tmp_path / "cut.png"), "--threads", "1", *POSENET]) in (2, 3)
    shutil.copy(DATA / f"{PERSON}.png", tmp_path / "copy.png")
    assert main(["estimate", str(tmp_path / "copy.png"), "--threads", "1", *POSENET]) == 0


def test_estimate_with_a_box(capsys: pytest.CaptureFixture[str]) -> None:
    label = GOLDEN["people"][PERSON]["label_keypoints_2d_px"]
    xs, ys = [p[0] for p in label], [p[1] for p in label]
    box = f"{min(xs):.1f},{min(ys):.1f},{max(xs):.1f},{max(ys):.1f}"
    assert main(["estimate", str(DATA / f"{PERSON}.png"), "--json", "--box", box, "--threads", "1", *POSENET]) == 0
    assert len(json.loads(capsys.readouterr().out)["joints"]) == 15
    with pytest.raises(SystemExit) as exc:
        main(["estimate", str(DATA / f"{PERSON}.png"), "--box", "1,2,3"])
    assert exc.value.code == 2 and "a person box is X0,Y0,X1,Y1" in capsys.readouterr().err
    assert main(["estimate", str(DATA / f"{PERSON}.png"), "--box", "30,30,10,10"]) == 2
    assert "x0 < x1" in capsys.readouterr().err
