"""Take the README/docs screenshots of the viewer in headless Chromium, default settings.

Run from the repository root (needs Debian's chromium and the PyPI playwright package)::

    python benchmarks/viewer_screenshots.py   # docs/screenshots/viewer-*.png (6 pictures)

The server runs in this process; the page is driven like a user would (Play button), and the
script waits until the colony is mid-run before each shot. viser's permanent "software WebGL"
notification is hidden for the pictures.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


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

    from tests.support.chromium import viewer_tab
    from tests.support.viewer_fixtures import wait_for

    args.out.mkdir(parents=True, exist_ok=True)
    with viewer_tab(args.scene, args.width, args.height, 120_000,
                    prefix="antlink-shots-") as tab:
        page, session, client = tab.page, tab.session, tab.client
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

        def click_text(text: str) -> None:  # folder titles: open a collapsed folder
            page.evaluate("""t => {
                const all = [...document.querySelectorAll('body *')].filter(
                    e => e.textContent.trim() === t);
                all.sort((a, b) => a.querySelectorAll('*').length
                                   - b.querySelectorAll('*').length);
                all[0].click(); all[0].scrollIntoView({block: 'start'});
            }""", text)

        # The lesson at Fig. 2 (its folder opened, Next figure twice).
        session.request("race", False)
        click_text("Lesson: the paper's figures")
        for _ in range(2):
            page.get_by_role("button", name="Next figure").evaluate("b => b.click()")
            time.sleep(1.0)
        wait_for(lambda: session.lesson is not None and session.lesson[1] == 1, 60)
        wait_for(lambda: session.dstep_i >= 14, 120)
        session.request("pause")
        shot("viewer-lesson.png")
        # The probability inspector on V6 after a few colony iterations.
        session.request("lesson", "off")
        session.request("animate", False)
        for _ in range(5):
            session.request("step")
        wait_for(lambda: session.iteration >= 5, 60)
        session.request("inspect", "V6")
        wait_for(lambda: session.inspecting == "V6", 30)
        for title in ("Lesson: the paper's figures", "Controls", "Stats",
                      "Dijkstra: the sets M and N", "Probability inspector"):
            click_text(title)  # fold the others away, open the inspector
            time.sleep(0.5)
        shot("viewer-inspector.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
