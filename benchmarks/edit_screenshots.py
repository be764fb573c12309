"""Screenshots of the edit flow in headless Chromium, every control at its default.

Run from the repository root (needs Debian's chromium and the PyPI playwright package)::

    python benchmarks/edit_screenshots.py   # docs/screenshots/viewer-edit-*.png (6 pictures)

Driven like a user: the Edit tab, *Draw obstacle*, real mouse clicks on the canvas where the
browser's camera projects the corners (``tests/test_e2e_edit.py``), Play. Shots: the polygon
being drawn (its preview), a refused polygon (self-intersecting: the notification and the
magenta outline), the edited scene with its new route and the colony running on it, the new
obstacle selected in edit mode, a robot radius with the inflated obstacles, and viser's command
palette (Ctrl+K) listing the Edit tab's keys after Ctrl+Z took the radius back. viser's
permanent "software WebGL" notification is removed; our own notifications stay in the pictures.
"""

from __future__ import annotations

import argparse
import sys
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

    from tests.support.chromium import to_screen, viewer_tab
    from tests.support.viewer_fixtures import wait_for

    args.out.mkdir(parents=True, exist_ok=True)
    with viewer_tab("paper", args.width, args.height, 120_000,
                    prefix="antlink-shots-") as tab:
        page, s, client = tab.page, tab.session, tab.client
        ed = s.editor

        def shot(name: str, settle: float = 4.0) -> None:
            assert s.wait_idle(60)
            time.sleep(settle)  # let SwiftShader render the last frame
            page.evaluate(HIDE_WEBGL)
            page.screenshot(path=str(args.out / name))
            print("wrote", args.out / name, flush=True)

        def click(x: float, y: float) -> None:
            box = page.locator("canvas").first.bounding_box()
            page.mouse.click(*to_screen(client.camera, box, (x, y, 0.0)))

        def draw(corners, close: bool) -> None:
            page.get_by_role("button", name="Draw obstacle").evaluate("b => b.click()")
            wait_for(lambda: ed.draft == [], 60)
            for k, (x, y) in enumerate(corners):
                click(x, y)
                wait_for(lambda k=k: len(ed.draft or ()) > k, 60)
                time.sleep(0.6)
            if close:
                page.get_by_role("button", name="Close polygon").evaluate("b => b.click()")
                wait_for(lambda: ed.draft is None, 60)

        assert s.wait_idle(60)
        time.sleep(2.0)
        page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
        # 1. drawing: three corners of a polygon across the route, preview shown
        draw([(85.0, 95.0), (120.0, 85.0), (125.0, 115.0)], close=False)
        shot("viewer-edit-drawing.png")
        page.get_by_role("button", name="Cancel drawing").evaluate("b => b.click()")
        wait_for(lambda: ed.draft is None, 60)
        # 2. refused: a bow tie (its edges cross)
        draw([(85.0, 95.0), (125.0, 115.0), (120.0, 85.0), (90.0, 120.0)], close=True)
        wait_for(lambda: "Edit refused" in page.evaluate("() => document.body.innerText"),
                 60, 0.3)
        shot("viewer-edit-refused.png", settle=1.5)
        time.sleep(4.0)  # the notification closes
        # 3. the polygon drawn properly: new links, new route, the colony on it
        draw([(85.0, 95.0), (120.0, 85.0), (125.0, 115.0), (90.0, 120.0)], close=True)
        wait_for(lambda: len(s.scene.obstacles) == 5, 60)
        page.get_by_role("tab", name="Run").click(force=True, timeout=60_000)
        page.get_by_role("button", name="Play").evaluate("b => b.click()")
        wait_for(lambda: s.iteration >= 30, 240)
        s.request("pause")
        page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
        shot("viewer-edit-done.png")
        # 4. edit mode: the new obstacle selected (outline, corners, its move gizmo)
        page.get_by_label("edit mode (click to select)").evaluate("b => b.click()")
        wait_for(lambda: ed.enabled, 60)
        time.sleep(1.0)
        click(105.0, 102.0)
        wait_for(lambda: ed.selected == 4, 60)
        shot("viewer-edit-selected.png")
        # 5. a robot radius: the inflated obstacles, translucent, around the real ones
        s.request("radius", 5.0, client)
        wait_for(lambda: s.scene.radius == 5.0, 60)
        time.sleep(6.0)  # past the edit's notification
        shot("viewer-edit-radius.png")
        # 6. the keys: Ctrl+Z takes the radius back (the canvas has the focus), the new
        # obstacle selected again, Ctrl+K: viser's palette lists the Edit tab's keys with
        # those that cannot act now (the drawing's) greyed out
        page.keyboard.press("Control+Z")
        wait_for(lambda: s.scene.radius == 0.0, 60)
        click(105.0, 102.0)
        wait_for(lambda: ed.selected == 4, 60)
        assert s.wait_idle(60)
        time.sleep(6.0)  # past the edit's notification
        page.keyboard.press("Control+K")
        page.get_by_placeholder("Search commands...").wait_for()
        shot("viewer-edit-keys.png", settle=2.0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
