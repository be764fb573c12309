"""Screenshot of the viewer on your own ROS map, as ``antlink serve MAP --start X Y --target
X Y`` serves it (headless Chromium, every control at its default; Play pressed, then paused
at about ``--iteration``).

Run from the repository root (needs Debian's chromium and the PyPI playwright package)::

    python benchmarks/viewer_map_screenshot.py /path/to/map.yaml --start -2 -0.5 \\
        --target 1.8 0.5   # docs/screenshots/viewer-slam-map.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("map", help="a ROS map YAML (or any scene)")
    ap.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"))
    ap.add_argument("--target", nargs=2, type=float, metavar=("X", "Y"))
    ap.add_argument("--out", type=Path,
                    default=ROOT / "docs" / "screenshots" / "viewer-slam-map.png")
    ap.add_argument("--iteration", type=int, default=40, help="shoot at about this iteration")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=960)
    args = ap.parse_args(argv)

    from planner.formats.endpoints import load_with_endpoints
    from tests.support.chromium import play_to, shoot, viewer_tab

    # the load of antlink serve: once, the flags applied first
    scene, _ = load_with_endpoints(args.map, start=args.start, target=args.target)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with viewer_tab(scene, args.width, args.height, 120_000, prefix="antlink-shots-") as tab:
        page = tab.page
        page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")
        play_to(tab, args.iteration)
        shoot(tab, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
