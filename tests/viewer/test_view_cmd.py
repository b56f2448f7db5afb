"""`pose2robot view`: static snapshot, bad inputs (exit 2), and the live server until Ctrl-C."""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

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


def _children(pid: int) -> list[int]:
    """Pids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_until(condition, timeout_s: float) -> bool:  # noqa: ANN001
    """Poll ``condition`` until it holds or ``timeout_s`` passed (a generous bound for a loaded machine)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@contextlib.contextmanager
def _serving_viewer(skeleton_path: Path):
    """``pose2robot view`` as a subprocess, once it printed its URL: (process, url, meshcat server pid)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "pose2robot", "view", "--skeleton", str(skeleton_path), "--interval", "0.2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
        env=dict(os.environ),
        # Ctrl-C must reach the viewer even when the test runner itself was started as a background job
        # (a non-interactive shell's `cmd &` ignores SIGINT, and the child would inherit that)
        preexec_fn=_default_sigint,
    )
    try:
        url = None
        deadline = time.monotonic() + 120
        with selectors.DefaultSelector() as sel:
            sel.register(proc.stdout, selectors.EVENT_READ)
            while url is None and time.monotonic() < deadline and proc.poll() is None:
                if sel.select(timeout=1.0):
                    line = proc.stdout.readline().decode()
                    if line.startswith("open "):
                        url = line.split()[1]
        if url is None:
            err = proc.stderr.read().decode() if proc.poll() is not None else "no URL within 120 s"
            if "meshcat server did not start" in err:
                pytest.skip(f"meshcat server cannot start here: {err[-300:]}")
            pytest.fail(f"viewer did not start: {err[-1000:]}")
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=30) as resp:
            assert resp.status == 200
        children = _children(proc.pid)
        assert len(children) == 1, children  # the meshcat server
        yield proc, url, children[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _refused(url: str) -> bool:
    try:
        urllib.request.urlopen(url, timeout=2)
    except OSError:
        return True
    return False


linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads child processes from /proc")


@linux_only
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_a_stop_signal_ends_the_viewer_and_its_meshcat_server(two_poses, sig) -> None:
    """Ctrl-C, ``kill`` and a closed terminal all stop the viewer cleanly: exit 0, the meshcat server child
    is gone and its port is free (issue 13 item 17: on SIGTERM / SIGHUP the child kept serving)."""
    with _serving_viewer(two_poses) as (proc, url, child):
        proc.send_signal(sig)
        assert proc.wait(timeout=60) == 0
        assert "viewer stopped" in proc.stderr.read().decode()
        assert _wait_until(lambda: not _alive(child), 30), f"meshcat server {child} outlived the viewer"
        assert _refused(url)


@linux_only
def test_the_meshcat_server_ends_when_the_viewer_is_killed_hard(two_poses) -> None:
    """SIGKILL gives the viewer no chance to clean up: the child ends by itself (PR_SET_PDEATHSIG, else its
    parent watcher) and frees the port."""
    with _serving_viewer(two_poses) as (proc, url, child):
        proc.kill()
        proc.wait(timeout=30)
        assert _wait_until(lambda: not _alive(child), 30), f"meshcat server {child} outlived the viewer"
        assert _refused(url)


@pytest.mark.parametrize("robot", ["inmoov", "nao"])
def test_html_snapshot_of_another_robot(robot, skeleton_file, tmp_path, capsys) -> None:
    from pose2robot.viewer.robot_visuals import robot_visuals

    out = tmp_path / f"{robot}.html"
    assert main(["view", "--skeleton", str(skeleton_file), "--robot", robot, "--html", str(out)]) == 0
    page = out.read_text()
    assert "MeshCat.Viewer" in page
    # one command per mesh node (human 18 + the robot's links) plus the curves, skeleton and camera
    assert page.count('fetch("data:') > 18 + len(robot_visuals(robot))
    yumi = tmp_path / "yumi.html"
    assert main(["view", "--skeleton", str(skeleton_file), "--html", str(yumi)]) == 0
    assert page != yumi.read_text()
