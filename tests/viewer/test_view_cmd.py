"""`pose2robot view`: static snapshot, bad inputs (exit 2), and the live server until Ctrl-C."""

from __future__ import annotations

import json
import os
import selectors
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

from pose2robot.cli.main import main
from pose2robot.twins.human.skeleton import Skeleton

from .conftest import random_skeleton


@pytest.fixture
def skeleton_file(tmp_path):
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(Skeleton(random_skeleton(1)).to_json()))
    return path


@pytest.fixture
def two_poses(tmp_path):
    path = tmp_path / "poses.jsonl"
    path.write_text("\n".join(json.dumps(Skeleton(random_skeleton(k)).to_json()) for k in (1, 2)) + "\n")
    return path


def test_html_snapshot(skeleton_file, tmp_path, capsys) -> None:
    out = tmp_path / "sub" / "scene.html"
    assert main(["view", "--skeleton", str(skeleton_file), "--html", str(out)]) == 0
    page = out.read_text()
    assert "MeshCat.Viewer" in page
    assert page.count('fetch("data:') > 40
    assert str(out) in capsys.readouterr().out


@pytest.mark.parametrize(
    "extra",
    [
        [],  # no input
        ["img.png", "--skeleton", "{skel}"],  # two inputs
        ["{missing}"],  # image file does not exist
        ["--skeleton", "{missing}"],  # skeleton file does not exist
        ["--skeleton", "{two}", "--html", "{out}"],  # --html takes one pose
        ["--skeleton", "{skel}", "--html", "{dir}"],  # --html is a folder
        ["--skeleton", "{skel}", "--interval", "0"],  # bad interval
    ],
)
def test_bad_inputs_exit_2(extra, skeleton_file, two_poses, tmp_path, capsys) -> None:
    subs = {
        "skel": skeleton_file,
        "two": two_poses,
        "missing": tmp_path / "nope.json",
        "out": tmp_path / "x.html",
        "dir": tmp_path,
    }
    argv = ["view"] + [a.format(**subs) for a in extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def test_serves_until_ctrl_c(two_poses) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "pose2robot", "view", "--skeleton", str(two_poses), "--interval", "0.2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
        env=dict(os.environ),
    )
    try:
        url = None
        deadline = time.monotonic() + 60
        with selectors.DefaultSelector() as sel:
            sel.register(proc.stdout, selectors.EVENT_READ)
            while url is None and time.monotonic() < deadline and proc.poll() is None:
                if sel.select(timeout=1.0):
                    line = proc.stdout.readline().decode()
                    if line.startswith("open "):
                        url = line.split()[1]
        if url is None:
            err = proc.stderr.read().decode() if proc.poll() is not None else "no URL within 60 s"
            if "meshcat server did not start" in err:
                pytest.skip(f"meshcat server cannot start here: {err[-300:]}")
            pytest.fail(f"viewer did not start: {err[-1000:]}")
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as resp:
            assert resp.status == 200
        time.sleep(0.5)  # both poses shown
        assert proc.poll() is None  # still serving
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        with pytest.raises(OSError):  # the meshcat server went with it
            urllib.request.urlopen(url, timeout=2)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
