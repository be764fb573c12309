"""End to end in headless Chromium: a ROS map zip chosen in the Edit tab's upload button
opens, with S and T placed and the notification saying so (issue 17 item 5).

Debian's chromium through the PyPI playwright package, as in tests/test_e2e_edit.py; the file
goes through the page's own file input (what the browser's file dialog fills in), so the
upload travels as viser's web client sends it.
"""

from __future__ import annotations

import pytest

from tests.support.chromium import CHROMIUM, MISSING, viewer_tab
from tests.support.slam_map import ROOM, slam_pgm, slam_yaml, zip_bytes
from tests.support.viewer_fixtures import wait_for

pytestmark = [
    pytest.mark.slow,  # Chromium starts in seconds and renders on the CPU
    pytest.mark.skipif(not CHROMIUM.exists(), reason=MISSING),
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning"),
]


def test_upload_a_ros_map_zip_in_chromium(tmp_path):
    pytest.importorskip("playwright.sync_api")
    archive = tmp_path / "lab-map.zip"
    archive.write_bytes(zip_bytes({"lab.yaml": slam_yaml(), "lab.pgm": slam_pgm()}))
    scenes = tmp_path / "scenes"
    with viewer_tab("paper", 1000, 700, scenes_dir=scenes) as tab:
        page, s = tab.page, tab.session
        page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
        button = page.get_by_role("button", name="Upload scene or map")
        button.wait_for()
        page.locator("input[type=file]").set_input_files(str(archive))
        wait_for(lambda: s.scene.name == "lab", timeout=60)
        assert s.wait_idle(60) and s.errors == 0 and s.route.reachable
        xmin, ymin, xmax, ymax = ROOM
        for x, y in s.endpoints.values():
            assert xmin < x < xmax and ymin < y < ymax
        text = wait_for(lambda: (t := page.evaluate("() => document.body.innerText"))
                        and "S and T placed" in t and t, timeout=60, interval=0.5)
        assert "lab.yaml has no start or target" in text
        assert (scenes / "lab-map.json").exists()
