"""Edit mode through a real server and a websocket "browser" (issue 10, viewer side).

Every edit operation as a browser sends it (scene clicks as rays, gizmo drags, buttons,
uploads), the refusals (invalid polygons, forged values), the user scene directory (autosave
restored after a server restart, save as, upload) and the server surviving all of it with
one-line warnings.
"""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from planner.formats.load import load_scene
from tests.support.viewer_fixtures import connect, send_upload, wait_for

# A tab's last frame may be queued as it closes (viewer/app.py says why that is expected).
pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")

EYE = np.array([100.0, -150.0, 250.0])
SQUARE = [(90.0, 90.0), (110.0, 90.0), (110.0, 110.0), (90.0, 110.0)]


def ground_click(browser, x: float, y: float, z: float = 0.0) -> None:
    """A click whose ray from EYE meets the point (x, y, z), as viser's client sends it."""
    d = np.array([x, y, z]) - EYE
    d /= np.linalg.norm(d)
    browser.send("ScenePointerMessage", event_type="click", ray_origin=tuple(map(float, EYE)),
                 ray_direction=tuple(map(float, d)), screen_pos=((0.5, 0.5),), modifier=None)


def upload(browser, handle, name: str, content: bytes, parts: int = 1) -> None:
    send_upload(browser, handle, name, content, parts, mime="application/json")


def settle(s) -> None:
    assert s.wait_idle(30)


def draw(browser, s, corners, close: str = "first") -> None:
    """Draw Obstacle, click the corners, close it (first corner, double click or button)."""
    browser.click(s.panels.edit.draw)
    wait_for(lambda: s.editor.draft == [])
    for x, y in corners:
        ground_click(browser, x, y)
    wait_for(lambda: s.editor.draft is None or len(s.editor.draft) == len(corners))
    if close == "first":
        ground_click(browser, corners[0][0] + 0.3, corners[0][1] + 0.2)
    elif close == "double":
        ground_click(browser, *corners[-1])
    else:
        browser.click(s.panels.edit.close)
    wait_for(lambda: s.editor.draft is None)
    settle(s)


def n_obstacles(s) -> int:
    return len(s.scene.obstacles)


def test_draw_a_polygon_by_clicks(tab):
    browser, s, _ = tab
    settle(s)
    links0, route0 = len(s.problem.free_space.links), s.route.dijkstra.length
    draw(browser, s, SQUARE)
    assert n_obstacles(s) == 5
    assert s.scene.obstacles[4].equals(load_scene("paper").obstacles[0].__class__(SQUARE))
    assert len(s.problem.free_space.links) != links0  # links rebuilt around it
    assert s.route.dijkstra.length != pytest.approx(route0)  # a new route
    assert s.phase in ("colony", "done")  # the colony restarted on it at once
    assert s.iteration <= 1
    wait_for(lambda: "Scene edited: colony restarted" in browser.notifications())
    assert "colony restarted" in s.panels.edit.status.content
    assert s.entry.startswith("user/autosave-paper-")
    assert s.panels.scene.value == s.entry and s.entry in s.panels.scene.options
    assert s.editor.stack.can_undo and not s.panels.edit.undo.disabled
    assert s.animate and s.run.animate  # an S/T move after the edit animates Dijkstra again
    s.request("move", ("S", (20.0, 150.0), True), None)
    wait_for(lambda: s.endpoints["S"] == (20.0, 150.0))
    settle(s)
    assert s.phase == "dijkstra"


def test_close_by_double_click_and_button_and_cancel(tab):
    browser, s, _ = tab
    settle(s)
    draw(browser, s, [(90.0, 90.0), (110.0, 90.0), (100.0, 105.0)], close="double")
    assert n_obstacles(s) == 5
    draw(browser, s, [(15.0, 95.0), (30.0, 95.0), (22.0, 108.0)], close="button")
    assert n_obstacles(s) == 6
    browser.click(s.panels.edit.draw)
    wait_for(lambda: s.editor.draft == [])
    ground_click(browser, 20.0, 60.0)
    wait_for(lambda: s.editor.draft == [(pytest.approx(20.0), pytest.approx(60.0))])
    assert len(s.editor.view.draft_points.points) == 1  # the preview shows the corner
    browser.click(s.panels.edit.cancel)
    wait_for(lambda: s.editor.draft is None)
    settle(s)
    assert n_obstacles(s) == 6 and len(s.editor.view.draft_points.points) == 0


@pytest.mark.parametrize("corners, words", [
    ([(90.0, 90.0), (110.0, 110.0), (110.0, 90.0), (90.0, 110.0)], "not a simple polygon"),
    ([(10.0, 170.0), (30.0, 170.0), (30.0, 190.0), (10.0, 190.0)], "start"),
    ([(130.0, 95.0), (150.0, 95.0), (140.0, 80.0)], "single point"),
])
def test_invalid_polygon_refused_scene_unchanged(tab, corners, words, caplog):
    browser, s, _ = tab
    settle(s)
    before = s.scene.to_dict()
    route = s.route.dijkstra.length
    with caplog.at_level(logging.WARNING, logger="antlink.viewer"):
        draw(browser, s, corners, close="button")
        wait_for(lambda: "Edit refused" in browser.notifications())
    assert s.scene.to_dict() == before and s.route.dijkstra.length == route
    assert words in s.panels.edit.status.content
    assert any(words in r.getMessage() for r in caplog.records)
    assert not any(r.exc_info for r in caplog.records)  # one line, no traceback
    assert len(s.editor.view.draft.points) == len(corners)  # the refused outline stays shown


def test_click_outside_the_field_and_too_few_corners(tab):
    browser, s, _ = tab
    browser.click(s.panels.edit.draw)
    wait_for(lambda: s.editor.draft == [])
    ground_click(browser, 250.0, 100.0)
    wait_for(lambda: "Edit refused" in browser.notifications())
    ground_click(browser, 50.0, 100.0)
    wait_for(lambda: len(s.editor.draft or ()) == 1)
    browser.click(s.panels.edit.close)
    wait_for(lambda: "Not possible" in browser.notifications())
    assert n_obstacles(s) == 4
    assert s.editor.draft == [(pytest.approx(50.0), pytest.approx(100.0))]  # still drawing


def select(browser, s, xy, expect: tuple[int | None, int | None]) -> None:
    """Click in edit mode and wait until (obstacle, corner) ``expect`` is selected."""
    if not s.editor.enabled:
        browser.set_value(s.panels.edit.mode, True)
        wait_for(lambda: s.editor.enabled)
    if expect != (None, None) and (s.editor.selected, s.editor.vertex) == expect:
        select(browser, s, (1.0, 1.0), (None, None))
    ground_click(browser, *xy)
    wait_for(lambda: (s.editor.selected, s.editor.vertex) == expect)
    settle(s)


def test_select_move_vertex_delete_undo_redo(tab):
    browser, s, cid = tab
    settle(s)
    paper = load_scene("paper")
    select(browser, s, (140.0, 55.0), (3, None))  # inside obstacle 4 (a triangle)
    assert s.editor.view.gizmo.visible and not s.panels.edit.delete.disabled
    c = paper.obstacles[3].centroid
    np.testing.assert_allclose(s.editor.view.gizmo.position[:2], (c.x, c.y))
    # move it: drag its gizmo 10 down
    browser.drag("/edit/gizmo", [(c.x, c.y - 5.0), (c.x, c.y - 10.0)], owner=str(cid))
    wait_for(lambda: s.scene.obstacles[3].bounds[1] == pytest.approx(30.0))
    settle(s)
    assert s.editor.selected == 3  # still selected, gizmo at the new centroid
    np.testing.assert_allclose(s.editor.view.gizmo.position[:2], (c.x, c.y - 10.0))
    # a corner: click near the apex (140, 70 now), drag it up
    select(browser, s, (140.5, 70.5), (3, 2))
    browser.drag("/edit/gizmo", [(140.0, 75.0)], owner=str(cid))
    wait_for(lambda: tuple(s.scene.obstacles[3].exterior.coords[2]) == (140.0, 75.0))
    # a move into S's way is refused, the gizmo goes back
    select(browser, s, (60.0, 140.0), (0, None))  # obstacle 1
    anchor = tuple(s.editor.anchor)
    browser.drag("/edit/gizmo", [(anchor[0] - 40.0, anchor[1] + 40.0)], owner=str(cid))
    wait_for(lambda: "Edit refused" in browser.notifications())
    settle(s)
    np.testing.assert_allclose(s.editor.view.gizmo.position[:2], anchor)
    assert s.scene.obstacles[0].equals(paper.obstacles[0])
    # delete it
    browser.click(s.panels.edit.delete)
    wait_for(lambda: n_obstacles(s) == 3)
    settle(s)
    assert s.editor.selected is None and s.panels.edit.delete.disabled
    # undo all three edits, redo one
    for _ in range(3):
        browser.click(s.panels.edit.undo)
    wait_for(lambda: not s.editor.stack.can_undo)
    settle(s)
    assert s.scene.to_dict()["obstacles"] == paper.to_dict()["obstacles"]
    assert s.route.dijkstra.length == pytest.approx(229.0611, abs=1e-4)  # the paper again
    assert s.panels.edit.undo.disabled and not s.panels.edit.redo.disabled
    browser.click(s.panels.edit.redo)
    wait_for(lambda: s.scene.obstacles[3].bounds[1] == pytest.approx(30.0))
    # a click on empty ground deselects
    select(browser, s, (100.0, 100.0), (None, None))
    assert not s.editor.view.gizmo.visible


def test_forged_and_invalid_edit_requests(tab, caplog):
    """What a browser may send: nothing kills the worker, refusals are one line."""
    browser, s, cid = tab
    settle(s)
    with caplog.at_level(logging.WARNING):
        browser.click(s.panels.edit.delete)  # nothing selected
        browser.click(s.panels.edit.undo)  # nothing to undo
        browser.click(s.panels.edit.close)  # nothing drawn
        browser.set_value(s.panels.edit.mode, True)
        wait_for(lambda: s.editor.enabled)
        browser.send("ScenePointerMessage", event_type="click", ray_origin=(0.0, 0.0, 1.0),
                     ray_direction=(0.0, 0.0, 1.0), screen_pos=((0.5, 0.5),), modifier=None)
        browser.send("ScenePointerMessage", event_type="click",
                     ray_origin=(float("nan"), 0.0, 1.0), ray_direction=(0.0, 0.0, -1.0),
                     screen_pos=((0.5, 0.5),), modifier=None)
        browser.drag("/edit/gizmo", [(1e300, -1e300)], owner=str(cid))  # nothing selected
        for kind, value in (("edit_drag", ("x", "end")), ("edit_drag", None),
                            ("edit_click", (1, 2)), ("radius", "wide"), ("save_as", None),
                            ("upload", None), ("draw", {"a": 1}), ("close", 3)):
            s.request(kind, value, None)
        s.request("cancel", None, None)  # the forged "draw" did start a drawing
        select(browser, s, (140.0, 55.0), (3, None))
        s.request("edit_drag", ((float("nan"), 0.0), "end"), None)
        s.request("edit_drag", ((1e308, 1e308), "end"), None)
        mesh = s.drawing.layers["obstacles"][0].name
        nan = float("nan")
        for value in ((mesh, (1.0, 2.0, 3.0), (nan, 0.0, 0.0), None, "end"),
                      (mesh, (1.0, 2.0, 3.0), (1.0, 2.0, 3.0), (0.0, 0.0, 1e308), "sideways"),
                      ("/antlink/nope", (1.0, 2.0, 3.0), (4.0, 5.0, 3.0), None, "end"),
                      (mesh, (1.0, 2.0), (4.0, 5.0, 3.0), None, "end"), (mesh,), None):
            s.request("mesh_drag", value, None)
        for value in (((0.0, 0.0, 1.0), (0.0, 0.0, 1.0)), ((nan, 0.0, 1.0), (0.0, 0.0, -1.0)),
                      "here", None):
            s.request("delete_at", value, None)
        settle(s)
    assert s.alive and s.errors == 0
    assert n_obstacles(s) == 4
    assert not any(r.exc_info for r in caplog.records)
    assert all("\n" not in r.getMessage() for r in caplog.records)
    # and it still edits
    draw(browser, s, SQUARE)
    assert n_obstacles(s) == 5


def test_autosave_restored_after_server_restart(tmp_path):
    from viewer.app import start_server

    app = start_server("paper", port=0, scenes_dir=tmp_path)
    try:
        browser, s, _ = connect(app)
        settle(s)
        draw(browser, s, SQUARE)
        edited, entry = s.scene.to_dict(), s.entry
        length = s.route.dijkstra.length
        wait_for(lambda: (tmp_path / (entry.removeprefix("user/") + ".json")).exists(), 10)
        browser.close()
    finally:
        app.stop()
    app = start_server("paper", port=0, scenes_dir=tmp_path)  # a new server, same directory
    try:
        browser, s, _ = connect(app)
        settle(s)
        assert entry in s.panels.scene.options  # offered again
        browser.set_value(s.panels.scene, entry)
        wait_for(lambda: s.entry == entry)
        settle(s)
        assert s.scene.to_dict() == edited  # loads identically
        assert s.route.dijkstra.length == length
        browser.close()
        # "Reopen my last autosave" after a reload finds it too
        browser, s, _ = connect(app)
        browser.click(s.panels.edit.restore)
        wait_for(lambda: s.entry == entry)
        browser.close()
    finally:
        app.stop()


def test_edit_just_before_the_tab_closes_is_autosaved(tmp_path):
    from viewer.app import start_server

    app = start_server("paper", port=0, scenes_dir=tmp_path)
    try:
        browser, s, _ = connect(app)
        settle(s)
        draw(browser, s, SQUARE)
        browser.close()  # well within the quiet interval
        wait_for(lambda: list(tmp_path.glob("autosave-*.json")), 10)
        (path,) = tmp_path.glob("autosave-*.json")
        assert len(load_scene(path).obstacles) == 5
    finally:
        app.stop()


def test_save_as_and_download(tab, app):
    browser, s, _ = tab
    settle(s)
    browser.set_value(s.panels.edit.name, "../../etc/x")
    wait_for(lambda: s.panels.edit.name.value == "../../etc/x")
    browser.click(s.panels.edit.save_as)
    wait_for(lambda: "Not possible" in browser.notifications())
    browser.set_value(s.panels.edit.name, "my room")
    wait_for(lambda: s.panels.edit.name.value == "my room")
    browser.click(s.panels.edit.save_as)
    wait_for(lambda: s.entry == "user/my room")
    path = app.store.dir / "my room.json"
    assert load_scene(path).name == "my room" and "user/my room" in s.panels.scene.options
    browser.click(s.panels.edit.download)
    start = wait_for(lambda: browser.of_type("FileTransferStartDownload"))
    assert start[-1]["filename"] == "my_room.json"
    parts = wait_for(lambda: browser.of_type("FileTransferPart"))
    data = json.loads(b"".join(p["content"] for p in parts
                               if p["transfer_uuid"] == start[-1]["transfer_uuid"]))
    assert data == json.loads(path.read_text())


def test_upload(tab, app):
    browser, s, _ = tab
    settle(s)
    maze = load_scene("maze").to_dict()
    upload(browser, s.panels.edit.upload, "my maze.json", json.dumps(maze).encode(), parts=3)
    wait_for(lambda: s.scene.name == "maze")
    settle(s)
    assert s.entry == "user/my maze" and (app.store.dir / "my maze.json").exists()
    assert s.scene.to_dict()["obstacles"] == maze["obstacles"]


@pytest.mark.parametrize("name, content, words", [
    ("big.json", b" " * (2 * 1024 * 1024 + 1), "upload limit"),
    ("scene.exe", b"{}", "not a scene file"),
    ("bad.json", b"{not json", "bad.json"),
    ("bad.json", b'{"name": "x"}', "missing field"),
    ("in.json", json.dumps({**load_scene("paper").to_dict(), "start": [145, 60]}).encode(),
     "inside obstacle"),
])
def test_upload_refusals(tab, name, content, words, caplog):
    browser, s, _ = tab
    settle(s)
    with caplog.at_level(logging.WARNING):
        upload(browser, s.panels.edit.upload, name, content)
        wait_for(lambda: any(words in r.getMessage() for r in caplog.records))
        settle(s)
    assert s.scene.name == "paper" and s.alive and s.errors == 0
    assert not any(r.exc_info for r in caplog.records)
    wait_for(lambda: "Not possible" in browser.notifications())
    assert "/tmp" not in " ".join(r.getMessage() for r in caplog.records)  # the user's name


def test_incremental_redraw_matches_a_full_build(app):
    """An edit redraws in place (build_scene(keep=True)); the nodes equal a fresh build's."""
    b1, s1, _ = connect(app)
    b2, s2, _ = connect(app)
    try:
        settle(s1)
        ground = s1.drawing.nodes["ground"]
        draw(b1, s1, SQUARE)  # an obstacle more, links and labels change
        s1.request("delete", None, None)  # nothing selected: refused, nothing changes
        select(b1, s1, (60.0, 140.0), (0, None))
        s1.request("edit_drag", ((70.0, 150.0), "end"), None)  # wherever the anchor was
        wait_for(lambda: s1.editor.edits == 2)
        settle(s1)
        assert s1.drawing.nodes["ground"] is ground  # kept, not re-added
        wait_for(lambda: (app.store.dir / (s1.entry.removeprefix("user/") + ".json")).exists())
        b2.set_value(s2.panels.scene, s1.entry)  # a full build of the same scene
        wait_for(lambda: s2.entry == s1.entry)
        settle(s2)
        d1, d2 = s1.drawing, s2.drawing
        assert sorted(d1.nodes) == sorted(d2.nodes)
        for key in ("links", "midpoints", "cells", "graph"):  # (the runs' phases differ)
            np.testing.assert_array_equal(d1.nodes[key].points, d2.nodes[key].points)
        for key in [k for k in d1.nodes if k.startswith(("labels/", "obstacles/"))]:
            np.testing.assert_allclose(d1.nodes[key].position, d2.nodes[key].position)
            assert d1.nodes[key].visible == d2.nodes[key].visible, key
        for key in [k for k in d1.nodes if k.startswith("obstacles/")]:
            np.testing.assert_array_equal(d1.nodes[key].vertices, d2.nodes[key].vertices)
        assert d1.marker == d2.marker and d1.visible == d2.visible
    finally:
        b1.close()
        b2.close()


def test_robot_radius_slider(tab, caplog):
    """The radius is a scene edit: inflated outlines drawn, undoable, refused near S/T."""
    browser, s, _ = tab
    settle(s)
    slider = s.panels.edit.radius
    assert slider is not None and slider.max == pytest.approx(10.0)  # 5 % of the paper field
    browser.set_value(slider, 4.0)
    wait_for(lambda: s.scene.radius == 4.0)
    settle(s)
    assert s.editor.view.inflated is not None and s.editor.view.inflated.opacity < 1
    from planner.scene.cspace import inflated_outlines

    outlines = inflated_outlines(s.scene)
    for real in s.scene.obstacles:  # drawn around the real ones
        assert any(o.contains(real) for o in outlines)
    browser.click(s.panels.edit.undo)
    wait_for(lambda: s.scene.radius == 0.0)
    settle(s)
    assert s.editor.view.inflated is None and slider.value == 0.0
    # S 5 from obstacle 1's corner (40, 140): a radius of 6 is refused, the slider goes back
    s.request("move", ("S", (35.0, 140.0), True), None)
    wait_for(lambda: s.endpoints["S"] == (35.0, 140.0))
    with caplog.at_level(logging.WARNING):
        browser.set_value(slider, 6.0)
        wait_for(lambda: "Edit refused" in browser.notifications())
    settle(s)
    assert s.scene.radius == 0.0 and slider.value == 0.0
    assert not any(r.exc_info for r in caplog.records)
    s.request("radius", 1e9, None)  # forged: beyond the slider
    s.request("radius", float("nan"), None)
    settle(s)
    assert s.scene.radius == 0.0 and s.alive and s.errors == 0


def test_cli_serve_scenes_dir_reaches_the_server(monkeypatch, tmp_path):
    import viewer.app
    from planner.cli.main import main

    seen = {}

    def fake_run_server(scene, **kw):
        seen.update(kw, scene=scene)
        return 0

    monkeypatch.setattr(viewer.app, "run_server", fake_run_server)
    assert main(["serve", "paper", "--port", "0", "--scenes-dir", str(tmp_path)]) == 0
    assert seen["scenes_dir"] == str(tmp_path)


def test_shared_session_edits(tmp_path):
    """--shared: one tab's edit is every tab's scene."""
    from viewer.app import start_server

    app = start_server("paper", port=0, shared=True, scenes_dir=tmp_path)
    try:
        b1, s, _ = connect(app)
        b2, s2, _ = connect(app)
        assert s is s2
        settle(s)
        draw(b1, s, SQUARE)
        assert n_obstacles(s) == 5
        mesh = s.drawing.nodes["obstacles/4"].name  # an edit's new mesh has a fresh name
        wait_for(lambda: b2.has_node(mesh))  # the other tab sees it
        b1.close()
        b2.close()
    finally:
        app.stop()


def test_random_button(tab, app):
    browser, s, _ = tab
    settle(s)
    panel = s.panels.edit
    browser.set_value(panel.random_n, 8)
    wait_for(lambda: panel.random_n.value == 8)
    browser.click(panel.random)
    wait_for(lambda: s.entry.startswith("user/autosave-random-8-1-"))
    settle(s)
    from planner.scene.random import random_scene

    want = random_scene(8, 1)
    assert s.scene.to_dict()["obstacles"] == want.to_dict()["obstacles"]  # same seed, same
    assert panel.random_seed.value == 2  # the next click gives another scene
    assert s.entry in s.panels.scene.options
    assert (app.store.dir / (s.entry.removeprefix("user/") + ".json")).exists()
    browser.click(panel.random)
    wait_for(lambda: s.entry.startswith("user/autosave-random-8-2-"))
    settle(s)
    assert s.scene.to_dict()["obstacles"] != want.to_dict()["obstacles"]
    draw(browser, s, [(1.0, 1.0), (3.0, 1.0), (2.0, 3.0)], close="button")  # editable too
    wait_for(lambda: s.editor.edits == 1 or "Edit refused" in browser.notifications())


@pytest.mark.parametrize("fmt, name", [("geojson", "maze.geojson"), ("wkt", "maze.wkt")])
def test_upload_other_formats(tab, app, fmt, name):
    """Whatever load_scene reads (world's GeoJSON and WKT) uploads too, loading the same."""
    from planner.formats.write import scene_text

    browser, s, _ = tab
    settle(s)
    maze = load_scene("maze")
    upload(browser, s.panels.edit.upload, name, scene_text(maze, fmt).encode())
    wait_for(lambda: s.entry.startswith("user/maze"))
    settle(s)
    assert s.scene.to_dict()["obstacles"] == maze.to_dict()["obstacles"]
    assert (s.scene.start, s.scene.target) == (maze.start, maze.target)


def test_dash_segments_vectorised_equals_the_loop():
    """The vectorised dashes (an edit re-dashes every link) are the per-link loop's, bit for bit."""
    from viewer.draw.primitives import dash_segments

    def loop(segments, dash, gap):
        out, period = [], dash + gap
        for a, b in np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2):
            d = b - a
            length = float(np.hypot(*d))
            if length <= 1e-12:
                continue
            starts = np.arange(0.0, length, period)
            u = d / length
            out.append(np.stack([a + starts[:, None] * u,
                                 a + np.minimum(starts + dash, length)[:, None] * u], axis=1))
        return np.concatenate(out) if out else np.zeros((0, 2, 2))

    rng = np.random.default_rng(3)
    for n in (0, 1, 7, 500):
        seg = rng.uniform(-50.0, 250.0, (n, 2, 2))
        if n > 2:
            seg[1, 1] = seg[1, 0]  # zero length: no dash
            seg[2, 1] = seg[2, 0] + (4.3, 0.0)  # exactly one period long
        np.testing.assert_array_equal(dash_segments(seg, 2.5, 1.8), loop(seg, 2.5, 1.8))


def test_switching_scene_right_after_an_edit_autosaves_that_edit(tab, app):
    browser, s, _ = tab
    settle(s)
    draw(browser, s, SQUARE)
    entry = s.entry
    browser.set_value(s.panels.scene, "maze")  # within the quiet interval
    wait_for(lambda: s.scene.name == "maze")
    path = app.store.dir / (entry.removeprefix("user/") + ".json")
    wait_for(path.exists)
    saved = load_scene(path)
    assert len(saved.obstacles) == 5 and saved.start == (20.0, 180.0)  # paper's, not maze's


def test_hidden_labels_follow_edits_when_shown(tab):
    """V labels are moved only while shown (an edit of forest renumbers most of its 464):
    labels hidden, two edits, then shown: every label sits on its link's midpoint again."""
    browser, s, _ = tab
    settle(s)
    browser.set_value(s.panels.layers["labels"], False)  # hide them
    wait_for(lambda: not s.drawing.visible["labels"])
    draw(browser, s, SQUARE)
    select(browser, s, (100.0, 100.0), (4, None))
    s.request("edit_drag", ((110.0, 100.0), "end"), None)
    wait_for(lambda: s.editor.edits == 2)
    settle(s)
    d = s.drawing
    mids = np.asarray(s.problem.free_space.midpoints)
    assert not any(d.nodes[k].visible for k in d.layer_keys["labels"])
    browser.set_value(s.panels.layers["labels"], True)  # show them again
    wait_for(lambda: d.visible["labels"])
    settle(s)
    assert d.layer_keys["labels"] == [f"labels/V{k + 1}" for k in range(len(mids))]
    assert not any(k.startswith("labels/V") and k not in d.layer_keys["labels"]
                   for k in d.nodes)
    for k, m in enumerate(mids):
        h = d.nodes[f"labels/V{k + 1}"]
        assert h.visible and h.text == f"V{k + 1}"
        np.testing.assert_allclose(h.position[:2], m, rtol=0, atol=1e-4)


def drag_mesh(browser, cid, name: str, grab, ground_points, end: bool = True,
              start: bool = True, camera=None) -> None:
    """Drag a scene node as viser's client does: the grab point on the node, then each pointer
    position on the camera-facing plane (here halfway along the camera's ray to the wanted
    ground point at the grab's height, which the server follows down)."""
    grab = tuple(map(float, grab))
    cam = np.asarray(camera, dtype=float)

    def msg(phase: str, at) -> None:
        p = np.array([at[0], at[1], grab[2]])
        on_plane = cam + 0.5 * (p - cam)
        browser.send("SceneNodeDragMessage", phase=phase, name=name, instance_index=None,
                     start_position=grab, start_screen_pos=(0.5, 0.5),
                     end_position=tuple(map(float, on_plane)), end_screen_pos=(0.5, 0.5),
                     button="left", modifier=None, owner=str(cid))

    if start:
        msg("start", grab[:2])
    for q in ground_points:
        msg("update", q)
    if end:
        msg("end", ground_points[-1])


def shift_click(browser, x: float, y: float, z: float = 0.0) -> None:
    d = np.array([x, y, z]) - EYE
    d /= np.linalg.norm(d)
    browser.send("ScenePointerMessage", event_type="click", ray_origin=tuple(map(float, EYE)),
                 ray_direction=tuple(map(float, d)), screen_pos=((0.5, 0.5),), modifier="shift")


def test_drag_an_obstacle_by_its_body(tab, app):
    """Issue 10: in edit mode an obstacle moves by dragging it (its mesh); the drag follows
    the pointer on the ground; outside edit mode the meshes are not draggable."""
    browser, s, cid = tab
    settle(s)
    camera = app.server.get_clients()[cid].camera.position  # as the view preset put it
    meshes = s.drawing.layers["obstacles"]
    assert not any(h._has_any_drag_callbacks() for h in meshes)
    paper = load_scene("paper")
    ring0 = np.asarray(paper.obstacles[0].exterior.coords[:-1])
    grab = (*paper.obstacles[0].representative_point().coords[0], s.drawing.wall)
    name = meshes[0].name
    drag_mesh(browser, cid, name, grab, [(grab[0] + 3, grab[1] + 2)], camera=camera)  # mode off
    settle(s)
    assert s.editor.edits == 0 and s.scene.obstacles[0].equals(paper.obstacles[0])
    browser.set_value(s.panels.edit.mode, True)
    wait_for(lambda: s.editor.enabled)
    settle(s)
    assert all(h._has_any_drag_callbacks() for h in s.drawing.layers["obstacles"])
    drag_mesh(browser, cid, name, grab, [(grab[0] + 2, grab[1] + 1)], end=False, camera=camera)
    wait_for(lambda: s.editor.selected == 0 and len(s.editor.view.ghost.points))
    settle(s)
    assert s.editor.edits == 0  # a drag in progress only shows its ghost
    drag_mesh(browser, cid, name, grab, [(grab[0] + 5, grab[1] + 3)], start=False,
              camera=camera)
    wait_for(lambda: s.editor.edits == 1)
    settle(s)
    moved = np.asarray(s.scene.obstacles[0].exterior.coords[:-1])
    np.testing.assert_allclose(moved, ring0 + (5.0, 3.0), rtol=0, atol=1e-9)
    assert not len(s.editor.view.ghost.points) and s.editor.dragging is None
    # the moved obstacle's new mesh is draggable too; a late update of the old drag is ignored
    new = s.drawing.layers["obstacles"][0]
    assert new.name != name and new._has_any_drag_callbacks()
    drag_mesh(browser, cid, new.name, grab, [(grab[0] + 9, grab[1])], start=False, end=False,
              camera=camera)
    settle(s)
    assert not len(s.editor.view.ghost.points) and s.editor.edits == 1
    browser.set_value(s.panels.edit.mode, False)
    wait_for(lambda: not s.editor.enabled)
    settle(s)
    assert not any(h._has_any_drag_callbacks() for h in s.drawing.layers["obstacles"])
    assert s.alive and s.errors == 0


def test_shift_click_deletes_an_obstacle(tab):
    """Issue 10: modifier-click deletes (in edit mode only, and only on an obstacle)."""
    browser, s, cid = tab
    settle(s)
    shift_click(browser, 60.0, 140.0)  # on obstacle 1, edit mode off: nothing
    settle(s)
    assert n_obstacles(s) == 4
    browser.set_value(s.panels.edit.mode, True)
    wait_for(lambda: s.editor.enabled)
    shift_click(browser, 5.0, 5.0)  # free ground: nothing
    settle(s)
    assert n_obstacles(s) == 4 and s.editor.edits == 0
    inside = load_scene("paper").obstacles[1].representative_point().coords[0]
    shift_click(browser, *inside)
    wait_for(lambda: n_obstacles(s) == 3)
    settle(s)
    assert s.editor.stack.can_undo and s.editor.selected is None
    browser.click(s.panels.edit.undo)
    wait_for(lambda: n_obstacles(s) == 4)
    settle(s)
    assert s.alive and s.errors == 0
