"""Screenshot of the viewer's Scene tab (headless Chromium, every control at its default):
the paper scene, Play pressed and paused at about ``--iteration``, then the Scene tab opened,
scrolled to Download path (CSV, GeoJSON, nav_msgs YAML) and Upload scene or map.

Run from the repository root (needs Debian's chromium and the PyPI playwright package)::

    python benchmarks/scene_tab_screenshot.py   # docs/screenshots/viewer-scene-tab.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="paper")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "docs" / "screenshots" / "viewer-scene-tab.png")
    ap.add_argument("--iteration", type=int, default=40, help="shoot at about this iteration")
    args = ap.parse_args(argv)

    from tests.support.chromium import play_to, shoot, viewer_tab

    args.out.parent.mkdir(parents=True, exist_ok=True)
    with viewer_tab(args.scene, 1280, 960, 120_000, prefix="antlink-shots-") as tab:
        page = tab.page
        play_to(tab, args.iteration)
        page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")
        page.get_by_role("tab", name="Scene").click()
        # the panel scrolled to the path downloads (below the fold at 1280 x 960)
        page.get_by_text("Download path").first.scroll_into_view_if_needed()
        shoot(tab, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
