"""Real peers for the page test: a uvicorn server in a thread and headless Chromium (``tests/browser_peer.py``),
plus a small DOM reader for Chromium's ``--dump-dom`` output."""

from __future__ import annotations

import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from html.parser import HTMLParser

import uvicorn
from browser_peer import CHROMIUM, FLAGS, artifacts_dir, chromium

__all__ = ["CHROMIUM", "Dom", "ServerThread", "artifacts_dir", "chromium", "dump_dom_until", "dump_with_console"]


def dump_with_console(url: str, budget_ms: int = 15000) -> tuple[str, list[str]]:
    """``--dump-dom`` of ``url`` and the page's console messages (Chromium logs them to stderr, e.g. every
    Content-Security-Policy violation: "Refused to execute inline script ...")."""
    with tempfile.TemporaryDirectory() as profile:
        done = subprocess.run(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--window-size=1300,1250",
             f"--virtual-time-budget={budget_ms}", "--enable-logging=stderr", "--v=0", "--dump-dom", url],
            check=True, capture_output=True, text=True, timeout=180,
        )  # fmt: skip
    return done.stdout, [line for line in done.stderr.splitlines() if ":CONSOLE" in line]


class ServerThread:
    """``with ServerThread(app) as url:`` serves ``app`` with uvicorn on a free loopback port."""

    def __init__(self, app) -> None:  # noqa: ANN001
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self) -> str:
        self.thread.start()
        deadline = time.monotonic() + 20
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.02)
        return f"http://127.0.0.1:{self.sock.getsockname()[1]}"

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)
        self.sock.close()


VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class Dom(HTMLParser):
    """Attributes and text (with descendants') of every element with an id, the page title, and the cells'
    attributes of table rows by their ``data-joint``."""

    def __init__(self, html: str) -> None:
        super().__init__()
        self.by_id: dict[str, dict[str, str]] = {}
        self.text: dict[str, str] = {}
        self.rows: dict[str, list[dict[str, str]]] = {}
        self.counts: dict[str, int] = {}
        self.title = ""
        self.body: dict[str, str] = {}
        self._stack: list[tuple[str, str | None]] = []
        self._row: str | None = None
        self.feed(html)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.counts[tag] = self.counts.get(tag, 0) + 1
        if tag == "body":
            self.body = a
        if "id" in a:
            self.by_id[a["id"]] = a
            self.text.setdefault(a["id"], "")
        if tag == "tr" and "data-joint" in a:
            self._row = a["data-joint"]
            self.rows[self._row] = []
        elif tag == "td" and self._row is not None:
            self.rows[self._row].append(a)
        if tag not in VOID:
            self._stack.append((tag, a.get("id")))

    def handle_endtag(self, tag: str) -> None:
        if tag == "tr":
            self._row = None
        for i in range(len(self._stack) - 1, -1, -1):
            if self._stack[i][0] == tag:
                del self._stack[i:]
                break

    def handle_data(self, data: str) -> None:
        if self._stack and self._stack[-1][0] == "title":
            self.title += data
        for _, element in self._stack:
            if element is not None:
                self.text[element] += data


def dump_dom_until(
    url: str, finished: Callable[[Dom], bool], tries: int = 4, budget_ms: int = 15000
) -> tuple[Dom, int]:
    """The page's DOM once ``finished(dom)`` holds, and how many page loads that took (at most ``tries``).

    Chromium's virtual-time budget can run out while a request to the (real, in-process) server is still
    pending on a loaded machine; the page then has not finished. Each reload doubles the budget (15, 30, 60,
    120 s of virtual time by default): a quiet machine needs one load, a machine at load 10 up to four."""
    loads = 0
    while True:
        dom = Dom(chromium(url, "--dump-dom", budget_ms=budget_ms * 2**loads))
        loads += 1
        if finished(dom) or loads == tries:
            return dom, loads
