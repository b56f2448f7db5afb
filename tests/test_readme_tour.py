"""The README's "60-second tour", read from README.md itself (issue 13 item 12).

By default every line of the tour's ```bash block is parsed by the real CLI parser and every file it
reads must exist (fast). Marked slow, the whole tour runs as a user would type it, in a scratch folder
with ``examples/`` linked in: ``plc-sim`` (and the other ``&`` lines) start in the background on free
ports substituted for the README's, ``view`` and ``serve`` are started, asked whether they answer (the
meshcat page, ``GET /api/health``) and stopped, and every other line must exit 0 without a traceback.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
#: Output files that tour lines write (and later lines read): not expected to exist beforehand.
WRITTEN = {"skeleton.json", "report/", "demo.json", "timefn.json", "plan.json"}
LONG_RUNNING = {"serve", "view"}


def tour_lines() -> list[str]:
    """The command lines of the ```bash block under "## 60-second tour", comments removed."""
    text = (REPO / "README.md").read_text()
    section = text.split("## 60-second tour", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block, "no ```bash block under '## 60-second tour'"
    lines = [re.sub(r"\s+#\s.*$", "", line).strip() for line in block.group(1).splitlines()]
    return [line for line in lines if line]


def _argv(line: str) -> list[str]:
    """The pose2robot arguments of a tour line (what precedes ``pose2robot``, e.g. VAR=value, and a trailing
    & dropped)."""
    words = shlex.split(line.rstrip("&"))
    assert "pose2robot" in words, line
    return words[words.index("pose2robot") + 1 :]


def test_the_tour_is_there_and_every_line_parses() -> None:
    from pose2robot.cli.main import build_parser

    lines = tour_lines()
    assert len(lines) >= 15
    commands = set()
    for line in lines:
        argv = _argv(line)
        args = build_parser([argv[0]]).parse_args(argv)  # SystemExit (a usage error) fails the test
        commands.add(args.command)
    for wanted in ("map", "plc-sim", "send", "stop", "estimate", "run", "view", "report", "serve"):
        assert wanted in commands
    for wanted in ("robot-sim", "bvh-send", "stream", "record", "fit", "optimise", "play"):
        assert wanted in commands


def test_every_file_the_tour_reads_is_shipped() -> None:
    for line in tour_lines():
        for word in _argv(line):
            is_path = ("/" in word and not word.startswith("http")) or word.endswith((".json", ".jsonl", ".bvh"))
            if is_path and word not in WRITTEN:
                assert (REPO / word).exists(), f"{word} (in the tour line {line!r}) is not in the repository"


def test_the_tour_box_lies_inside_the_tour_photo() -> None:
    from pose2robot.vision.geometry import clip_box, parse_box
    from pose2robot.vision.image_io import read_image

    [line] = [ln for ln in tour_lines() if "--box" in ln]
    argv = _argv(line)
    box = parse_box(argv[argv.index("--box") + 1])
    photo = read_image(REPO / argv[1])
    h, w = photo.shape[:2]
    assert clip_box(box, h, w) == box  # inside: nothing cut off
    assert box == parse_box((REPO / "examples" / "photo_box.txt").read_text().strip())


# ---- the whole tour ------------------------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Tour:
    """Runs tour lines in ``folder`` with the worktree's code; remembers background processes."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.env = {**os.environ, "PYTHONPATH": str(REPO), "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}"}
        self.env["POSE2ROBOT_CACHE_DIR"] = os.environ.get("POSE2ROBOT_CACHE_DIR", str(folder / "cache"))
        self.ports = {5020: _free_port(), 5810: _free_port(), 7001: _free_port()}
        self.background: list[tuple[str, subprocess.Popen[str]]] = []

    def substitute(self, line: str) -> str:
        for readme_port, port in self.ports.items():
            line = re.sub(rf"\b{readme_port}\b", str(port), line)
        if _argv(line)[0] == "serve":
            line += f" --port {_free_port()}"
        return line

    def start(self, line: str) -> subprocess.Popen[str]:
        return subprocess.Popen(
            ["bash", "-c", line],
            cwd=self.folder,
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def run(self, line: str) -> str:
        proc = subprocess.run(
            ["bash", "-c", line], cwd=self.folder, env=self.env, capture_output=True, text=True, timeout=600
        )
        assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        assert "Traceback" not in proc.stderr, proc.stderr
        return proc.stdout


def _wait_for_line(proc: subprocess.Popen[str], pattern: str, timeout_s: float = 180.0) -> str:
    """The first output line of ``proc`` matching ``pattern`` (its start-up message)."""
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
        seen.append(line)
        if re.search(pattern, line):
            return line
    raise AssertionError(f"no line matching {pattern!r} from the process; it printed {''.join(seen)[-2000:]}")


def _stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT) -> int:
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    try:
        return proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.wait(timeout=10)


def _get(url: str, timeout_s: float = 120.0) -> tuple[int, bytes]:
    """GET ``url`` once the server listens (it may print its URL just before it binds)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(url, timeout=30) as response:  # noqa: S310 - loopback URL it printed
                return response.status, response.read()
        except urllib.error.URLError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


@pytest.fixture
def tour(tmp_path: Path) -> Iterator[Tour]:
    (tmp_path / "examples").symlink_to(REPO / "examples")
    t = Tour(tmp_path)
    yield t
    for _, proc in t.background:
        _stop(proc, signal.SIGTERM)


@pytest.mark.slow
def test_the_whole_tour_runs(tour: Tour) -> None:
    for readme_line in tour_lines():
        line = tour.substitute(readme_line)
        command = _argv(line)[0]
        if line.endswith("&"):
            proc = tour.start(line.rstrip("& "))
            port = next(str(p) for p in tour.ports.values() if str(p) in line)
            _wait_for_line(proc, re.escape(port))  # the start-up message names the port it listens on
            tour.background.append((command, proc))
        elif command in LONG_RUNNING:
            proc = tour.start(line)
            try:
                url = re.search(r"http://\S+", _wait_for_line(proc, r"http://127\.0\.0\.1:\d+/")).group(0)
                if command == "serve":
                    status, body = _get(url.rstrip("/") + "/api/health")
                    assert status == 200 and json.loads(body)["status"] == "ok"
                else:
                    status, _ = _get(url)
                    assert status == 200
            finally:
                assert _stop(proc) in (0, -signal.SIGINT, 130), f"{line} did not stop cleanly on Ctrl-C"
        else:
            out = tour.run(line)
            if command == "bvh-send":  # the `stream --listen &` line got the take and ends by itself
                listener = next(p for c, p in tour.background if c == "stream")
                assert listener.wait(timeout=120) == 0 and listener.stdout is not None
                assert '"frames": 120' in listener.stdout.read()
            if command == "map" and "--json" in line:
                assert json.loads(out)["limits_ok"] is True
    assert (tour.folder / "report" / "report.html").is_file()
