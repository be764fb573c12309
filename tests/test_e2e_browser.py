"""End to end in headless Chromium: the page loads, renders, shows the controls, and plays.

Uses Debian's chromium (``/usr/bin/chromium``, installed by CI) through the PyPI playwright
package; never ``playwright install``. WebGL renders on the CPU (SwiftShader), so waits are
generous. Skipped, with the reason, only when the browser binary is missing.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests.support.chromium import CHROMIUM, MISSING, viewer_tab
from tests.support.viewer_fixtures import wait_for

pytestmark = [
    pytest.mark.slow,  # Chromium starts in seconds and renders on the CPU
    pytest.mark.skipif(not CHROMIUM.exists(), reason=MISSING),
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning"),
]

ITERATION = re.compile(r"Iteration\s+(\d+)\s*/")


@pytest.fixture(scope="module")
def browser_page(tmp_path_factory):
    pytest.importorskip("playwright.sync_api")
    with viewer_tab("paper", 800, 560, scenes_dir=tmp_path_factory.mktemp("scenes")) as tab:
        yield tab.app, tab.page


def _text(page) -> str:
    """The page's visible text in one round trip (locator queries are slow under SwiftShader)."""
    return page.evaluate("() => document.body.innerText")


def _iteration_shown(page) -> int | None:
    m = ITERATION.search(_text(page))
    return int(m.group(1)) if m else None


def test_controls_are_present(browser_page):
    _, page = browser_page
    buttons = page.evaluate("() => [...document.querySelectorAll('button')].map(b => b.innerText)")
    for name in ("Play", "Pause", "Step", "Reset"):
        assert any(name == b.strip() for b in buttons), (name, buttons)
    # The status line (above the tabs) is a markdown update that can arrive after the panel
    # under load: wait for it rather than reading the first frame of the page.
    def status_shown() -> str | None:
        text = _text(page)
        return text if "Dijkstra step 0 /" in text else None

    text = wait_for(status_shown, timeout=120, interval=0.5)
    for word in ("Parameters", "Scene", "Convergence", "Stats", "speed (iterations/s)",
                 "Reveal optimum"):
        assert word in text, word
    assert "168.37" not in text  # the answer stays hidden before Play (issue 9 item 3)


def test_page_loads_and_canvas_renders(browser_page):
    app, page = browser_page
    assert page.title() == "Viser"  # viser's web client is what the server serves
    client = next(iter(app.server.get_clients().values()))

    def colours(img) -> int:
        return len(np.unique(np.asarray(img)[..., :3].reshape(-1, 3) // 16, axis=0))

    renders: list = []

    def colourful():  # the first render can come before the scene has arrived
        renders.append(client.get_render(300, 480, transport_format="png", timeout=120))
        return colours(renders[-1]) > 20

    wait_for(colourful, timeout=120, interval=1.0,
             describe=lambda: f"{colours(renders[-1])} colours in the last render")
    img = renders[-1]
    rgb = np.asarray(img)[..., :3].reshape(-1, 3).astype(int)
    assert rgb.std() > 10, "canvas looks blank"
    assert len(np.unique(rgb // 16, axis=0)) > 20, "canvas shows too few colours"
    # The obstacle colour (slate blue-grey, lit) is somewhere in the picture.
    slate = (np.abs(rgb - (92, 104, 122)).max(axis=1) < 60) & (rgb[:, 2] > rgb[:, 0])
    assert slate.sum() > 200


def test_play_advances_the_iteration_shown(browser_page):
    app, page = browser_page
    session = next(iter(app.sessions.values()))
    # A click through the DOM: playwright's actionability wait can stall while SwiftShader
    # keeps the main thread busy, the DOM click is what a user's click triggers anyway.
    page.get_by_role("button", name="Play").evaluate("b => b.click()")
    wait_for(lambda: session.playing, timeout=30)
    wait_for(lambda: (_iteration_shown(page) or 0) >= 3, timeout=90, interval=0.5,
             describe=lambda: f"the iteration shown is {_iteration_shown(page)}")
    page.get_by_role("button", name="Pause").evaluate("b => b.click()")
    wait_for(lambda: not session.playing, timeout=30)
    assert session.wait_idle(30)
    # The browser's uPlot chart (viser's test point): x fixed to 0..Nc, the curve up to the
    # iteration reached (issue 9 item 1: it showed one point and a negative x axis).
    nc, it = session.params.iterations, session.iteration
    js = ("() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(p => "
          "[p.chart.scales.x.min, p.chart.scales.x.max, p.chart.data[0].length, "
          "p.chart.data[0][p.chart.data[0].length - 1]])")
    charts = wait_for(lambda: (c := page.evaluate(js)) and c[0][3] == it and c, timeout=60,
                      interval=0.5, describe=lambda: f"the page's charts: {page.evaluate(js)}")
    xmin, xmax, n, last = charts[0]
    assert (xmin, xmax) == (0, nc) and n == it and last == it, charts


def test_view_switch_moves_the_camera(browser_page):
    app, page = browser_page
    client = next(iter(app.server.get_clients().values()))
    before = np.asarray(client.get_render(300, 480, transport_format="png", timeout=120))
    page.get_by_role("tab", name="Scene").click(force=True, timeout=60_000)
    page.get_by_role("button", name="2D").evaluate("b => b.click()")
    # The browser reports its camera back: the plan view's 10 degree field of view.
    wait_for(lambda: abs(client.camera.fov - np.radians(10.0)) < 1e-3, timeout=60)
    after = np.asarray(client.get_render(300, 480, transport_format="png", timeout=120))
    diff = np.abs(before[..., :3].astype(int) - after[..., :3].astype(int)).mean()
    assert diff > 5, f"the picture hardly changed ({diff:.1f})"


def test_no_console_errors_from_the_scene(browser_page):
    """Issue 9 item 10: no "Invalid color buffer length" (empty point clouds) on any load."""
    app, page = browser_page
    session = next(iter(app.sessions.values()))
    session.request("scene", "maze")  # a scene load, then back
    wait_for(lambda: session.scene.name == "maze", timeout=60)
    session.request("scene", "paper")
    wait_for(lambda: session.scene.name == "paper", timeout=60)
    assert session.wait_idle(60)
    # A barrier in the browser: it answers a render request after applying (and rendering)
    # what it was sent before; the evaluate round trip delivers the console messages logged
    # meanwhile.
    client = next(iter(app.server.get_clients().values()))
    client.get_render(300, 480, transport_format="png", timeout=120)
    page.evaluate("() => 0")
    bad = [e for e in page.console_errors if "color buffer" in e]
    assert not bad, bad


def _click_text(page, text: str) -> None:
    """Click the innermost element showing exactly ``text`` (folder titles, options)."""
    page.evaluate("""t => {
        const all = [...document.querySelectorAll('body *')].filter(
            e => e.textContent.trim() === t);
        if (!all.length) throw new Error('no element with text ' + t);
        all.sort((a, b) => a.querySelectorAll('*').length - b.querySelectorAll('*').length);
        all[0].click();
    }""", text)


def _wait_text(page, text: str, timeout: float = 60) -> None:
    wait_for(lambda: text in _text(page), timeout=timeout)


def test_lesson_race_inspector_in_the_browser(browser_page):
    """Issue 9 end to end: the lesson's captions, the race's stats, the inspector's table."""
    app, page = browser_page
    session = next(iter(app.sessions.values()))
    page.get_by_role("tab", name="Run").click(force=True, timeout=60_000)
    # Lesson: "Next figure" starts it at Fig. 1, the caption appears on the page.
    _click_text(page, "Lesson: the paper's figures")
    page.get_by_role("button", name="Next figure").evaluate("b => b.click()")
    _wait_text(page, "Fig. 1: the environment")
    page.get_by_role("button", name="Next figure").evaluate("b => b.click()")
    _wait_text(page, "Fig. 2: the Dijkstra route")
    wait_for(lambda: session.playing, timeout=30)
    page.get_by_role("button", name="Pause").evaluate("b => b.click()")
    wait_for(lambda: not session.playing, timeout=30)
    # Race: the checkbox, then Steps; the stats name the leader.
    page.get_by_label("Race: A classic vs B improved").evaluate("b => b.click()")
    wait_for(lambda: session.run.params_b is not None, timeout=30)
    page.get_by_label("animate Dijkstra").evaluate("b => b.click()")  # straight to the colony
    wait_for(lambda: session.phase == "colony", timeout=30)
    for _ in range(3):
        page.get_by_role("button", name="Step").evaluate("b => b.click()")
    wait_for(lambda: session.run.snapshot_b is not None, timeout=60)
    wait_for(lambda: "leads by" in _text(page) or "tie at iteration" in _text(page), 60)
    assert "B (improved) best" in _text(page)
    # Inspector: pick V6 in its dropdown; the table of the factors appears.
    _click_text(page, "Probability inspector")
    box = page.locator("input[value='off']").first
    box.evaluate("b => b.click()")
    _click_text(page, "V6")
    wait_for(lambda: session.inspecting == "V6", timeout=30)
    _wait_text(page, "τ^α")
    assert "P ∝ τ^α · η^β · γ^ε" in _text(page)


def _inputs_of(page, label: str):
    """The number inputs in the row of the control labelled ``label``."""
    return page.locator(f"text={label}").first.locator("xpath=ancestor::div[.//input][1]//input")


def test_start_field_and_replay_in_the_browser(browser_page):
    """Issue 9 end to end: typing S's x moves S; the replay box shows a past iteration."""
    app, page = browser_page
    session = next(iter(app.sessions.values()))
    session.request("race", False)
    session.request("animate", False)
    wait_for(lambda: session.phase == "colony" and session.run.params_b is None, timeout=30)
    for _ in range(4):
        session.request("step")
    wait_for(lambda: session.iteration >= 4, timeout=60)
    assert session.wait_idle(60)
    page.get_by_role("tab", name="Run").click(force=True, timeout=60_000)
    replay = _inputs_of(page, "replay iteration (0 = live)").last
    replay.fill("2")
    replay.press("Enter")
    wait_for(lambda: session.cursor == 2, timeout=60)
    _wait_text(page, "Replay iteration 2")
    page.get_by_role("button", name="Play").evaluate("b => b.click()")
    wait_for(lambda: session.cursor is None, timeout=30)
    page.get_by_role("button", name="Pause").evaluate("b => b.click()")
    page.get_by_role("tab", name="Scene").click(force=True, timeout=60_000)
    x = _inputs_of(page, "S (x, y)").first
    x.fill("30")
    x.press("Tab")
    # the field's value is recorded first; the session's worker then re-plans the route
    wait_for(lambda: session.endpoints["S"][0] == 30.0
             and session.route.start == (30.0, 180.0), timeout=60)
    assert session.endpoints["S"][1] == 180.0
