"""Headless Chromium as a real peer of the page tests (flags from the shared NOTES: no network chatter).

Imported as ``browser_peer`` by the test packages (pytest puts ``tests/`` on ``sys.path`` for them).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed: "
                                    "apt-get install -y chromium")  # fmt: skip


def artifacts_dir() -> Path:
    """tests/artifacts/, kept out of git by its own .gitignore."""
    ARTIFACTS.mkdir(exist_ok=True)
    ignore = ARTIFACTS / ".gitignore"
    if not ignore.exists():
        ignore.write_text("*\n")
    return ARTIFACTS


def chromium(url: str, *action: str, width: int = 1300, height: int = 1250, budget_ms: int = 8000) -> str:
    """Run headless Chromium on ``url`` with ``action`` (``--dump-dom`` or ``--screenshot=F``); stdout."""
    with tempfile.TemporaryDirectory() as profile:
        done = subprocess.run(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={profile}",
                f"--window-size={width},{height}",
                f"--virtual-time-budget={budget_ms}",
                *action,
                url,
            ],
            check=True,
            capture_output=True,
            text=True,
            timeout=180,
        )
    return done.stdout
