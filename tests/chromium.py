"""Headless Debian Chromium on a viewer: shared by the browser tests and the screenshot scripts
in ``benchmarks/`` (PyPI playwright with ``executable_path``; never ``playwright install``)."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from tests.viewer_fixtures import wait_for

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@contextmanager
def viewer_page(app: Any, width: int, height: int, timeout_ms: int = 60_000) -> Iterator[Any]:
    """A Chromium page (its own throw-away profile) showing ``app``'s viewer: the canvas is up
    and the tab's session exists. ``page.console_errors`` collects the console's errors."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="antlink-chromium-")
    pw = sync_playwright().start()
    ctx = None
    try:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), args=FLAGS, headless=True,
            viewport={"width": width, "height": height})
        page = ctx.new_page()
        page.console_errors = []
        page.on("console", lambda m: page.console_errors.append(m.text)
                if m.type == "error" else None)
        page.set_default_timeout(timeout_ms)
        page.goto(f"http://127.0.0.1:{app.port}")
        page.wait_for_selector("canvas")
        wait_for(lambda: app.sessions, timeout=timeout_ms / 1000)
        yield page
    finally:
        if ctx is not None:
            ctx.close()
        pw.stop()
        shutil.rmtree(profile, ignore_errors=True)
