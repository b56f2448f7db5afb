"""Screenshots of a static page in headless Chromium (the shared peer: ``tests/browser_peer.py``)."""

from __future__ import annotations

from pathlib import Path

from browser_peer import artifacts_dir, chromium, needs_chromium

__all__ = ["artifacts_dir", "needs_chromium", "screenshot"]


def screenshot(page: Path, out: Path, width: int = 800, height: int = 600, budget_ms: int = 8000) -> Path:
    """Render the local ``page`` and save a PNG to ``out``."""
    chromium(page.resolve().as_uri(), f"--screenshot={out}", width=width, height=height, budget_ms=budget_ms)
    return out
