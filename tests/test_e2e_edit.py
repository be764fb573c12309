"""End to end in headless Chromium: draw a polygon obstacle by clicking the ground, and the
route changes (issue 10, viewer side).

Debian's chromium through the PyPI playwright package, as in tests/test_e2e_browser.py; never
``playwright install``. Clicks are real mouse clicks on the WebGL canvas at the pixels where
the browser's camera (as it reports it to the server) projects the wanted ground points.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from tests.support.chromium import (
    CHROMIUM,
    MISSING,
    Tab,
    next_frames,
    to_screen,
    viewer_tab,
    wait_camera,
)
from tests.support.viewer_fixtures import wait_for

pytestmark = [
    pytest.mark.slow,  # Chromium starts in seconds and renders on the CPU
    pytest.mark.skipif(not CHROMIUM.exists(), reason=MISSING),
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning"),
]


@contextmanager
def paper_tab(tmp_path) -> Iterator[Tab]:
    """The paper scene in a 1000x700 Chromium tab (its user scenes in ``tmp_path``), settled."""
    pytest.importorskip("playwright.sync_api")
    with viewer_tab("paper", 1000, 700, scenes_dir=tmp_path) as tab:
        yield tab


def test_draw_a_polygon_by_clicks_in_chromium(tmp_path):
    with paper_tab(tmp_path) as tab:
        page, s, client = tab.page, tab.session, tab.client
        route0 = s.route.dijkstra.length
        page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
        page.get_by_role("button", name="Draw obstacle").evaluate("b => b.click()")
        wait_for(lambda: s.editor.draft == [], timeout=60)
        wait_camera(tab)
        box = page.locator("canvas").first.bounding_box()
        corners = [(90.0, 90.0), (110.0, 90.0), (110.0, 110.0), (90.0, 110.0)]
        for k, (x, y) in enumerate(corners):
            px, py = to_screen(client.camera, box, (x, y, 0.0))
            page.mouse.click(px, py)
            wait_for(lambda k=k: len(s.editor.draft or ()) > k, timeout=60)
            time.sleep(0.6)  # time is the subject: closer clicks are a double click
        drawn = np.array(s.editor.draft)
        np.testing.assert_allclose(drawn, corners, atol=3.0)  # where the user clicked
        px, py = to_screen(client.camera, box, (*drawn[0], 0.0))
        page.mouse.click(px, py)  # the first corner again closes it
        wait_for(lambda: len(s.scene.obstacles) == 5, timeout=60)
        assert s.wait_idle(60)
        assert s.route.dijkstra.length != pytest.approx(route0)  # the route changed
        assert s.scene.obstacles[4].contains(s.scene.obstacles[4].centroid)
        wait_for(lambda: "colony restarted" in page.evaluate("() => document.body.innerText"),
                 timeout=60, interval=0.5)
        wait_for(lambda: list(tmp_path.glob("autosave-*.json")), timeout=30)


def test_keys_in_chromium(tmp_path):
    """Real key presses: Esc drops the polygon being drawn, Enter closes one, Delete deletes
    the selection, Ctrl+Z / Ctrl+Shift+Z undo and redo it; the same keys typed into a text or
    number box of the panel edit the box, not the scene."""
    with paper_tab(tmp_path) as tab:
        page, s, client = tab.page, tab.session, tab.client
        ed = s.editor
        page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
        wait_camera(tab)

        def click(x: float, y: float) -> None:
            box = page.locator("canvas").first.bounding_box()
            page.mouse.click(*to_screen(client.camera, box, (x, y, 0.0)))

        def start_drawing(corners) -> None:
            page.get_by_role("button", name="Draw obstacle").click()
            wait_for(lambda: ed.draft == [], timeout=60)
            for k, (x, y) in enumerate(corners):
                click(x, y)  # a canvas click also takes the focus off the button
                wait_for(lambda k=k: len(ed.draft or ()) > k, timeout=60)
                time.sleep(0.6)  # time is the subject: closer clicks are a double click
            ready("Cancel drawing", "Close polygon")

        def ready(*labels: str) -> None:
            """The page shows these buttons enabled, so their keys are bound: the worker
            enables a button and its commands at once and viser sends them together."""
            assert s.wait_idle(60)
            for label in labels:
                button = page.get_by_role("button", name=label, exact=True)
                wait_for(button.is_enabled, timeout=60, interval=0.1)
            next_frames(page)  # the hotkeys are bound after the render that enabled the buttons

        def focused() -> str:
            return page.evaluate("() => document.activeElement.tagName")

        start_drawing([(20.0, 60.0), (30.0, 60.0)])
        assert focused() == "BODY"
        page.keyboard.press("Escape")
        wait_for(lambda: ed.draft is None, timeout=60)
        assert s.wait_idle(60)
        assert len(ed.view.draft_points.points) == 0 and len(s.scene.obstacles) == 4
        wait_for(lambda: "Drawing cancelled" in page.evaluate("() => document.body.innerText"),
                 timeout=60, interval=0.5)
        start_drawing([(90.0, 90.0), (110.0, 90.0), (100.0, 105.0)])
        page.keyboard.press("Enter")
        wait_for(lambda: len(s.scene.obstacles) == 5, timeout=60)
        # select obstacle 1 in edit mode
        page.get_by_text("edit mode (click to select)").click()
        wait_for(lambda: ed.enabled, timeout=60)
        click(60.0, 140.0)
        wait_for(lambda: ed.selected == 0, timeout=60)
        ready("Delete selected", "Undo")
        # typing in the panel's boxes: the keys stay there (Delete, Ctrl+Z are enabled now)
        def box(label: str):  # the text or number box in the row of this label
            row = page.locator("div.mantine-Flex-root").filter(
                has=page.get_by_text(label, exact=True)).last
            return row.locator("input:not([type=hidden])").first

        name, radius = box("name"), box("robot radius R")  # Save as' name, the slider's box
        name.click()
        page.keyboard.type("ab")
        page.keyboard.press("Backspace")
        wait_for(lambda: s.panels.edit.name.value == "a", timeout=60)  # it edited the box
        for key in ("Delete", "Backspace", "Control+Z", "Control+Shift+Z", "Control+Y",
                    "Escape", "Enter"):
            page.keyboard.press(key)
        radius.click()
        for key in ("Delete", "Control+Z", "Escape"):
            page.keyboard.press(key)
        assert focused() == "INPUT"
        # A barrier: a value typed after the keys reaches the server after whatever they sent.
        name.fill("after the keys")
        wait_for(lambda: s.panels.edit.name.value == "after the keys", timeout=60)
        assert s.wait_idle(60)
        assert ed.selected == 0 and len(s.scene.obstacles) == 5 and ed.stack.depth == 1
        assert s.scene.radius == 0.0
        # on the field: Delete, then Ctrl+Z brings the obstacle back, Ctrl+Shift+Z deletes again
        click(60.0, 140.0)  # the canvas gets the focus, obstacle 1 stays selected
        wait_for(lambda: focused() == "BODY", timeout=60)
        assert s.wait_idle(60) and ed.selected == 0
        page.keyboard.press("Delete")
        wait_for(lambda: len(s.scene.obstacles) == 4, timeout=60)
        ready("Undo")
        page.keyboard.press("Control+Z")
        wait_for(lambda: len(s.scene.obstacles) == 5, timeout=60)
        ready("Redo")
        page.keyboard.press("Control+Shift+Z")
        wait_for(lambda: len(s.scene.obstacles) == 4, timeout=60)
        assert s.alive and s.errors == 0


def test_drag_an_obstacle_in_chromium(tmp_path):
    """A real mouse drag on an obstacle in edit mode moves it by what the pointer travelled on
    the ground (viser's node drag, followed down from the camera); a Shift+click deletes it."""
    with paper_tab(tmp_path) as tab:
        page, s, client = tab.page, tab.session, tab.client
        page.get_by_role("tab", name="Edit").click(force=True, timeout=60_000)
        page.get_by_text("edit mode (click to select)").click()
        wait_for(lambda: s.editor.enabled, timeout=60)
        assert s.wait_idle(60)
        wait_camera(tab)
        box = page.locator("canvas").first.bounding_box()
        poly = s.scene.obstacles[0]
        ring0 = np.asarray(poly.exterior.coords[:-1])
        x, y = poly.representative_point().coords[0]
        wall = s.drawing.wall
        a = to_screen(client.camera, box, (x, y, wall))  # on its top face
        b = to_screen(client.camera, box, (x + 10.0, y - 6.0, wall))
        page.mouse.move(*a)
        page.mouse.down()
        for f in np.linspace(0.0, 1.0, 12)[1:]:
            page.mouse.move(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
            time.sleep(0.08)  # time is the subject: a drag is motion over frames (Chromium
            # merges the pointer moves of one frame into one)
        page.mouse.up()
        wait_for(lambda: s.editor.edits >= 1, timeout=60)
        assert s.wait_idle(60)
        moved = np.asarray(s.scene.obstacles[0].exterior.coords[:-1]) - ring0
        np.testing.assert_allclose(moved, np.broadcast_to(moved[0], moved.shape), atol=1e-9)
        np.testing.assert_allclose(moved[0], (10.0, -6.0), atol=1.0)  # a pixel is ~0.3 m
        page.keyboard.down("Shift")
        c = to_screen(client.camera, box, (*s.scene.obstacles[0].representative_point().coords[0],
                                           wall))
        page.mouse.click(*c)
        page.keyboard.up("Shift")
        wait_for(lambda: len(s.scene.obstacles) == 3, timeout=60)
        assert s.alive and s.errors == 0
