"""Screenshot of viser's command palette (Ctrl+K) listing the Edit tab's keys, in headless
Chromium, every control at its default.

Run from the repository root (needs Debian's chromium and the PyPI playwright package)::

    python benchmarks/keys_screenshot.py   # docs/screenshots/viewer-edit-keys.png

Driven like a user, with keys where there are some: the Edit tab, *Draw obstacle*, four real
mouse clicks on the canvas (``tests/test_e2e_edit.py``), Enter closes the polygon, edit mode on,
a click selects the new obstacle, Ctrl+K. The palette then shows *Delete selected* and *Undo*
enabled, the drawing's keys and *Redo* greyed out. viser's permanent "software WebGL"
notification is removed.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


HIDE_WEBGL = """() => { for (const n of document.querySelectorAll('.mantine-Notification-root')) {
  if (n.innerText.includes('WebGL')) n.style.display = 'none'; } }"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=960)
    args = ap.parse_args(argv)

    from tests.chromium import browser_tab, to_screen
    from tests.viewer_fixtures import wait_for
    from viewer.app import start_server

    args.out.mkdir(parents=True, exist_ok=True)
    app = start_server("paper", port=0, scenes_dir=tempfile.mkdtemp(prefix="antlink-shots-"))
    try:
        with browser_tab(app, args.width, args.height, 120_000, "antlink-shots-") as tab:
            page, s, client = tab.page, tab.session, tab.client
            ed = s.editor

            def click(x: float, y: float) -> None:
                box = page.locator("canvas").first.bounding_box()
                page.mouse.click(*to_screen(client.camera, box, (x, y, 0.0)))

            assert s.wait_idle(60)
            time.sleep(2.0)  # the camera the browser reports settles after the first frames
            page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
            page.get_by_role("button", name="Draw obstacle").evaluate("b => b.click()")
            wait_for(lambda: ed.draft == [], 60)
            for k, (x, y) in enumerate([(85.0, 95.0), (120.0, 85.0), (125.0, 115.0),
                                        (90.0, 120.0)]):
                click(x, y)
                wait_for(lambda k=k: len(ed.draft or ()) > k, 60)
                time.sleep(0.6)  # not a double click
            assert s.wait_idle(60)
            time.sleep(0.5)  # Enter's command is enabled in the browser
            page.keyboard.press("Enter")
            wait_for(lambda: len(s.scene.obstacles) == 5, 60)
            page.get_by_label("edit mode (click to select)").evaluate("b => b.click()")
            wait_for(lambda: ed.enabled, 60)
            click(105.0, 102.0)
            wait_for(lambda: ed.selected == 4, 60)
            assert s.wait_idle(60)
            time.sleep(6.0)  # past the edit's notification
            page.keyboard.press("Control+K")
            page.get_by_placeholder("Search commands...").wait_for()
            time.sleep(2.0)  # let SwiftShader render the last frame
            page.evaluate(HIDE_WEBGL)
            path = args.out / "viewer-edit-keys.png"
            page.screenshot(path=str(path))
            print("wrote", path, flush=True)
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
