"""Start-up of the command line (issue 13 item 11): what a command imports before it can answer.

``--help`` and ``map`` must not import torch (nor OpenCV, pymodbus or scipy.optimize for ``--help``), and
``estimate`` checks its photo and ``--box`` before torch and the weights load. Each case runs in a fresh
interpreter and reports ``sys.modules``; nothing here measures time (scripts/bench_startup.py does).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "cv2", "pymodbus", "scipy.optimize", "uvicorn", "fastapi", "meshcat")

_PROBE = """
import contextlib, io, json, sys
from pose2robot.cli.main import main
out, err = io.StringIO(), io.StringIO()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
    try:
        code = main(sys.argv[1:])
    except SystemExit as exc:
        code = exc.code
heavy = [m for m in HEAVY if m in sys.modules]
print(json.dumps({"code": code, "heavy": heavy, "stdout": out.getvalue(), "stderr": err.getvalue()}))
"""


def _probe(*argv: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", f"HEAVY = {HEAVY!r}\n{_PROBE}", *argv],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_help_imports_nothing_heavy() -> None:
    got = _probe("--help")
    assert got["code"] == 0 and "map" in got["stdout"] and "exit codes" in got["stdout"]
    assert got["heavy"] == []


def test_a_command_help_imports_nothing_heavy() -> None:
    got = _probe("map", "--help")
    assert got["code"] == 0 and "--fail-fast" in got["stdout"]
    assert got["heavy"] == []


def test_map_does_not_import_torch_or_opencv() -> None:
    got = _probe("map", "--skeleton", str(REPO / "examples" / "skeleton_wave.json"), "--json")
    assert got["code"] == 0 and json.loads(got["stdout"])["limits_ok"] is True
    assert "torch" not in got["heavy"] and "cv2" not in got["heavy"]


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (("estimate", "tests/data/vision/nope.png"), "no such file"),
        (("estimate", "README.md"), "not an image"),
        (("estimate", "tests/data/vision/person_a.png", "--box", "500,500,900,900"), "outside the image"),
    ],
)
def test_estimate_refuses_bad_input_before_loading_torch(argv: tuple[str, ...], pattern: str) -> None:
    got = _probe(*argv)
    assert got["code"] == 2 and pattern in got["stderr"], got["stderr"]
    assert "torch" not in got["heavy"]
