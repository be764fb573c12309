"""Take the README/docs screenshots of the viewer in headless Chromium, default settings.

Run from the repository root (needs Debian's chromium and the PyPI playwright package)::

    python benchmarks/viewer_screenshots.py     # docs/screenshots/viewer-{dijkstra,3d,2d,race}.png

The server runs in this process; the page is driven like a user would (Play button), and the
script waits until the colony is mid-run before each shot. viser's permanent "software WebGL"
notification is hidden for the pictures.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    ap.add_argument("--scene", default="paper")
    ap.add_argument("--iteration", type=int, default=40, help="shoot at about this iteration")
    ap.add_argument("--dijkstra-step", type=int, default=9,
                    help="shoot the Dijkstra search at this step")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=960)
    args = ap.parse_args(argv)

    from playwright.sync_api import sync_playwright

    from tests.viewer_fixtures import wait_for
    from viewer.app import start_server

    args.out.mkdir(parents=True, exist_ok=True)
    app = start_server(args.scene, port=0)
    profile = tempfile.mkdtemp(prefix="antlink-shots-")
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path="/usr/bin/chromium", args=FLAGS, headless=True,
                viewport={"width": args.width, "height": args.height})
            page = ctx.new_page()
            page.set_default_timeout(120_000)
            page.goto(f"http://127.0.0.1:{app.port}")
            page.wait_for_selector("canvas")
            session = next(iter(wait_for(lambda: app.sessions, 120).values()))
            client = next(iter(app.server.get_clients().values()))
            page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")

            def shot(name: str, settle: float = 3.0) -> None:
                wait_for(lambda: not session.playing and session.wait_idle(), 60)
                time.sleep(settle)  # let SwiftShader render the last frame
                page.screenshot(path=str(args.out / name))
                print("wrote", args.out / name, "at iteration", session.iteration,
                      "Dijkstra step", session.dstep_i, flush=True)

            # Default settings throughout: only Play/Pause, the view switch and, where the
            # picture says so, Reveal optimum or the race are used.
            page.get_by_role("button", name="Play").evaluate("b => b.click()")
            wait_for(lambda: session.dstep_i >= args.dijkstra_step, 120)
            session.request("pause")
            shot("viewer-dijkstra.png")
            session.request("play")
            wait_for(lambda: session.iteration >= args.iteration, 240)
            session.request("pause")
            shot("viewer-3d.png")
            session.request("view", "2D", client)
            session.request("reveal", True)
            session.request("play")
            wait_for(lambda: session.iteration >= 2 * args.iteration, 240)
            session.request("pause")
            shot("viewer-2d.png", 4.0)
            session.request("reveal", False)
            session.request("view", "3D", client)
            session.request("race", True)
            session.request("play")
            wait_for(lambda: session.run.colony_b is not None
                     and session.iteration >= 3 * args.iteration, 240)
            session.request("pause")
            shot("viewer-race.png")
            ctx.close()
    finally:
        app.stop()
        shutil.rmtree(profile, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
