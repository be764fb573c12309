"""Screenshots of the competing corridors (issue 11) in headless Chromium.

Run from the repository root (Debian's chromium and the PyPI playwright package)::

    python benchmarks/corridor_screenshots.py   # /tmp/antlink-corridors/*.png
    python benchmarks/corridor_screenshots.py --out docs/screenshots --only forest-k4

Two pictures: the forest scene at the DEFAULT settings (K = 1: the paper's single corridor,
no corridors layer) and the same scene with K = 4 after the run (the competing corridors,
labelled, the winner in gold), both in the 2D view.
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
    ap.add_argument("--out", type=Path, default=Path("/tmp/antlink-corridors"))
    ap.add_argument("--scene", default="forest")
    ap.add_argument("--only", choices=("default", "forest-k4"), default=None)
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

        def shot(name: str, settle: float = 4.0) -> None:
            wait_for(lambda: not session.playing and session.wait_idle(), 120)
            time.sleep(settle)  # let SwiftShader render the last frame
            page.screenshot(path=str(args.out / name))
            print("wrote", args.out / name, "at iteration", session.iteration, flush=True)

        session.request("view", "2D", client)
        session.request("animate", False)
        if args.only in (None, "default"):
            session.request("play")
            wait_for(lambda: session.iteration >= 60, 300)
            session.request("pause")
            shot("corridors-default.png")
        if args.only in (None, "forest-k4"):
            session.request("param", ("corridors", 4), client)
            wait_for(lambda: session.run.search is not None, 60)
            session.request("play")
            wait_for(lambda: session.phase == "done", 600)
            shot("viewer-corridors.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
