"""Headless Debian Chromium on a running viewer, for the browser tests and the screenshot
scripts in ``benchmarks/`` (the PyPI playwright package with ``executable_path``; never
``playwright install``, it cannot download here). WebGL renders on the CPU (SwiftShader).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tests.support.viewer_fixtures import wait_for

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
MISSING = ("Debian chromium not installed at /usr/bin/chromium "
           "(apt-get install chromium; .ci/run installs it)")


@dataclass
class Tab:
    """A browser tab on a viewer: the server, the page, the tab's session, its viser client."""

    app: Any
    page: Any
    session: Any
    client: Any


@contextmanager
def browser_tab(app: Any, width: int, height: int, timeout_ms: int = 60_000,
                prefix: str = "antlink-chromium-") -> Iterator[Tab]:
    """A Chromium page (its own throw-away profile) showing ``app``'s viewer, once the canvas
    is up and the tab's session exists. ``tab.page.console_errors`` collects the console's
    errors."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix=prefix)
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
        sessions = wait_for(lambda: app.sessions or app.shared_session, timeout=timeout_ms / 1000)
        session = sessions if not isinstance(sessions, dict) else next(iter(sessions.values()))
        client = next(iter(wait_for(app.server.get_clients, timeout=timeout_ms / 1000).values()))
        yield Tab(app, page, session, client)
    finally:
        if ctx is not None:
            ctx.close()
        pw.stop()
        shutil.rmtree(profile, ignore_errors=True)


@contextmanager
def viewer_tab(scene: Any, width: int, height: int, timeout_ms: int = 60_000,
               scenes_dir: Any = None, prefix: str = "antlink-chromium-") -> Iterator[Tab]:
    """A viewer on ``scene`` (its user scenes in ``scenes_dir``, else a throw-away directory)
    and a Chromium tab on it, settled; the server stops with the tab."""
    from viewer.app import start_server

    app = start_server(scene, port=0,
                       scenes_dir=scenes_dir if scenes_dir is not None
                       else tempfile.mkdtemp(prefix=prefix))
    try:
        with browser_tab(app, width, height, timeout_ms, prefix) as tab:
            assert tab.session.wait_idle(timeout_ms / 1000)
            yield tab
    finally:
        app.stop()


def wait_camera(tab: Tab, mode: str = "3D", timeout: float = 60) -> None:
    """Wait until the camera the browser reports is the viewer's ``mode`` preset: the first
    reports are the page's default camera, then the preset as its parts apply (to_screen
    needs the camera the browser draws with)."""
    from viewer.draw.camera import camera_preset

    pos, look, fov, _, _ = camera_preset(tab.session.scene.bounds, mode)

    def there() -> bool:
        cam = tab.client.camera
        return bool(np.allclose(cam.position, pos, atol=1e-3)
                    and np.allclose(cam.look_at, look, atol=1e-3)
                    and abs(cam.fov - fov) < 1e-4)

    wait_for(there, timeout, interval=0.05,
             describe=lambda: f"camera at {tab.client.camera.position}, "
                              f"looking at {tab.client.camera.look_at}; preset {pos}, {look}")


def next_frames(page: Any, frames: int = 2) -> None:
    """Return after the page has drawn ``frames`` more animation frames: what the last render
    committed has run its effects (a hotkey binds in one) by then."""
    page.evaluate("n => new Promise(done => { const f = k => k ? requestAnimationFrame("
                  "() => f(k - 1)) : done(); f(n); })", frames)


def to_screen(camera: Any, box: dict, xyz: Any) -> tuple[float, float]:
    """Page pixel of a world point seen by the browser's camera (perspective, vertical fov),
    as the browser reports the camera to the server; ``box`` is the canvas' bounding box."""
    pos = np.asarray(camera.position, float)
    fwd = np.asarray(camera.look_at, float) - pos
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, np.asarray(camera.up_direction, float))
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    v = np.asarray(xyz, float) - pos
    depth = float(v @ fwd)
    t = math.tan(camera.fov / 2.0)
    aspect = box["width"] / box["height"]
    nx = float(v @ right) / (depth * t * aspect)
    ny = float(v @ up) / (depth * t)
    return box["x"] + (nx + 1) / 2 * box["width"], box["y"] + (1 - ny) / 2 * box["height"]


def play_to(tab: Any, iteration: int, timeout_s: float = 240) -> None:
    """Press Play in the tab's page, then pause once its session reaches ``iteration`` and
    wait until the session is idle (a screenshot's starting point)."""
    tab.page.get_by_role("button", name="Play").evaluate("b => b.click()")
    wait_for(lambda: tab.session.iteration >= iteration, timeout_s)
    tab.session.request("pause")
    wait_for(lambda: not tab.session.playing and tab.session.wait_idle(), 60)


def shoot(tab: Any, out: Path, settle_s: float = 3.0) -> None:
    """A screenshot of the tab's page into ``out`` once SwiftShader has had ``settle_s`` to
    render the last frame (no DOM event says it has)."""
    import time

    time.sleep(settle_s)
    tab.page.screenshot(path=str(out))
    print("wrote", out, "at iteration", tab.session.iteration, flush=True)
