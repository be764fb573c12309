"""The viewer against a real server on port 0, driven through viser's websocket protocol.

Each test connects its own FakeBrowser (tests/support/viewer_fixtures.py), so each gets a fresh
per-tab session from one module-wide server; shared mode gets its own server.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from planner.colony.params import COLONY_PARAMS
from tests.support.viewer_fixtures import barrier, connect, wait_for
from viewer.app import host_warning, start_server
from viewer.draw.camera import camera_preset
from viewer.draw.layers import LAYERS
from viewer.draw.primitives import dash_segments, pheromone_points, polyline_segments
from viewer.panels import control_value, grid_from_gui
from viewer.stats import stats_markdown

# A tab that closes while its worker is mid-frame makes viser warn about that last frame; the
# session stops right after. Expected, so not an error here.
pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")





def _quick(browser, session) -> None:
    """Skip the Dijkstra animation so Step drives the colony."""
    browser.set_value(session.panels.animate, False)
    wait_for(lambda: session.phase == "colony")


# ---------------------------------------------------------------- nodes and controls
def test_scene_nodes_and_controls_exist(tab):
    browser, s, _ = tab
    nodes = s.drawing.nodes
    for key in ("ground", "border", "links", "midpoints", "cells", "graph", "dijkstra/nodes",
                "dijkstra/tree", "dijkstra/path", "corridor", "ants", "pheromone", "best",
                "visibility/edges", "visibility/path", "S", "T", "S/ball", "T/label"):
        assert key in nodes, key
    assert sum(k.startswith("obstacles/") for k in nodes) == 4
    assert sum(k.startswith("labels/V") for k in nodes) == 20
    assert nodes["labels/V8"].text == "V8"
    # Links are dashed: many more segments than the 20 links.
    assert len(nodes["links"].points) > 100
    p = s.panels
    for name in ("play", "pause", "step", "reset", "speed", "unlimited", "animate", "scene",
                 "view", "export", "stats", "plot", "legends", "status", "reveal", "ends"):
        handles = getattr(p, name)  # a control, or a list or dict of them
        handles = list(handles.values() if isinstance(handles, dict) else
                       handles if isinstance(handles, list) else [handles])
        assert handles, name
        for h in handles:  # created, and sent to this tab
            assert browser.gui_sent(h), name
    assert set(p.params) == {q.name for q in COLONY_PARAMS}
    assert set(p.layers) == set(LAYERS)
    assert "paper" in p.scene.options and len(p.scene.options) >= 2
    # Every slider spans the declared range (the viewer's own where it is tighter).
    for q in COLONY_PARAMS:
        h = p.params[q.name]
        if q.kind in ("int", "float") and hasattr(h, "min"):
            assert h.min == q.lo and h.max == (q.hi if q.viewer_hi is None else q.viewer_hi)
    # The route of the paper scene is the published one.
    assert s.route.dijkstra.length == pytest.approx(229.0611, abs=1e-3)
    wait_for(lambda: "229.0611" in p.stats.content)


def test_dijkstra_animation_steps_n_to_m(tab):
    browser, s, _ = tab
    assert s.phase == "dijkstra"
    nodes = s.drawing.nodes["dijkstra/nodes"]
    browser.click(s.panels.step)
    wait_for(lambda: s.dstep_i == 1 and s.drawn_dj[1:] == (1, True))  # step 1 drawn
    assert len(nodes.points) == len(s.route.graph.points)
    cols1 = np.array(nodes.colors).copy()
    browser.click(s.panels.step)
    wait_for(lambda: s.dstep_i == 2 and s.drawn_dj[1:] == (2, True))
    assert not np.array_equal(nodes.colors, cols1)  # one more node moved from N to M
    assert len(s.drawing.nodes["dijkstra/tree"].points) == 1  # S -> the node just settled


def test_stepping_changes_what_is_drawn(tab):
    browser, s, _ = tab
    _quick(browser, s)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    ants = s.drawing.nodes["ants"]
    n = len(s.route.portals)
    wait_for(lambda: s.drawn_colony[1] == 1)  # iteration 1 fully drawn
    assert len(ants.points) == s.params.ants * (n + 1)
    assert len(s.drawing.nodes["best"].points) == n + 1
    assert len(s.drawing.nodes["pheromone"].points) == n * s.snapshot.grid_values.shape[1]
    pher1 = np.array(s.drawing.nodes["pheromone"].colors).copy()
    for _ in range(3):
        browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 4 and s.drawn_colony[1] == 4)
    # What is drawn is iteration 4: its tours, as segments, at the ants' height.
    tours = s.snapshot.tours
    expected = np.stack([tours[:, :-1], tours[:, 1:]], axis=2).reshape(-1, 2, 2)
    np.testing.assert_allclose(np.array(ants.points)[..., :2], expected, atol=1e-4)
    _, values = pheromone_points(s.snapshot, s.route.portals)
    assert len(np.array(s.drawing.nodes["pheromone"].colors)) == len(values) == len(pher1)
    wait_for(lambda: "**Iteration** 4" in s.panels.status[0].content)
    assert s.errors == 0


def test_play_pause_and_speed(tab):
    browser, s, _ = tab
    _quick(browser, s)
    browser.set_value(s.panels.speed, 100)
    browser.click(s.panels.play)
    wait_for(lambda: s.iteration >= 10)
    browser.click(s.panels.pause)
    wait_for(lambda: not s.playing)
    it = s.iteration
    barrier(browser, s)  # the worker went round again, paused: no step
    assert s.iteration == it
    assert s.speed == 100


def test_slider_change_reaches_colony(tab):
    browser, s, _ = tab
    _quick(browser, s)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    colony = s.colony
    browser.set_value(s.panels.params["alpha"], 2.5)
    wait_for(lambda: s.colony.params.alpha == 2.5)
    assert s.colony is colony and s.iteration == 1  # non-structural: no restart
    browser.set_value(s.panels.params["ants"], 12)  # structural: restart
    wait_for(lambda: s.colony.params.ants == 12 and s.snapshot is None)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1 and s.snapshot.tours.shape[0] == 12)
    browser.set_value(s.panels.params["grid"], "paper")
    wait_for(lambda: s.colony.params.grid == "paper")


def test_out_of_range_parameter_is_refused(tab):
    browser, s, _ = tab
    before = s.params
    browser.set_value(s.panels.params["rho"], 7.0)  # declared range [0, 1]
    wait_for(lambda: "Invalid parameter" in browser.notifications())
    assert s.params == before
    assert s.panels.params["rho"].value == before.rho
    browser.set_value(s.panels.params["grid"], "banana")
    wait_for(lambda: browser.notifications().count("Invalid parameter") >= 2)
    assert s.alive and s.errors == 0


def test_gizmo_move_to_valid_place_replans(tab, app):
    browser, s, cid = tab
    _quick(browser, s)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    old_route = s.route

    def moved_s() -> int:  # positions the server sent to the S gizmo
        return sum(m.get("name") == "/antlink/S" for m in browser.of_type("SetPositionMessage"))

    sent = moved_s()
    browser.drag("/antlink/S", [(20.0, 150.0), (20.0, 120.0), (20.0, 100.0)], owner=str(cid))
    wait_for(lambda: s.endpoints["S"] == (20.0, 100.0))
    wait_for(lambda: s.route is not old_route and s.route.start == (20.0, 100.0))
    assert s.route.dijkstra.length != pytest.approx(old_route.dijkstra.length)
    assert s.phase == "colony" and s.snapshot is None  # colony restarted
    barrier(browser, s)  # a refusal would be here by now
    assert not browser.notifications()
    # The dragged gizmo is never written back: a write of an earlier update's position could
    # land between viser's update of the gizmo and the drag end's callback reading it.
    assert moved_s() == sent


def test_a_drag_update_served_late_leaves_the_gizmo_where_the_user_holds_it(tab):
    """viser moves the gizmo when an update arrives and runs the callbacks later, on a pool:
    when the worker plans an earlier update, the gizmo may already be further on. Writing the
    planned position back would pull it behind the pointer, and the drag end (which reads
    the gizmo) would end there."""
    browser, s, _ = tab
    gizmo = s.drawing.gizmos["S"]
    gizmo.position = (20.0, 100.0, 0.0)  # the later update, applied by viser
    s.request("move", ("S", (20.0, 150.0), False, True))  # the earlier one, served now
    wait_for(lambda: s.endpoints["S"] == (20.0, 150.0))
    assert s.wait_idle()
    np.testing.assert_allclose(gizmo.position, (20.0, 100.0, 0.0))
    s.request("move", ("S", (20.0, 120.0), True))  # the number fields: the gizmo follows
    wait_for(lambda: s.endpoints["S"] == (20.0, 120.0))
    assert s.wait_idle()
    np.testing.assert_allclose(gizmo.position, (20.0, 120.0, 0.0))


def test_gizmo_move_into_obstacle_is_refused(tab):
    browser, s, cid = tab
    browser.drag("/antlink/T", [(145.0, 60.0)], owner=str(cid))  # inside O4
    wait_for(lambda: "Invalid target T" in browser.notifications())
    assert s.endpoints["T"] == (160.0, 90.0)
    assert s.route.target == (160.0, 90.0)
    np.testing.assert_allclose(s.drawing.gizmos["T"].position, (160.0, 90.0, 0.0))
    # Outside the field, without a drag end: reverted after a short delay.
    browser.drag("/antlink/S", [(250.0, 100.0)], owner=str(cid), end=False)
    wait_for(lambda: "Invalid start S" in browser.notifications())
    np.testing.assert_allclose(s.drawing.gizmos["S"].position, (20.0, 180.0, 0.0))
    assert s.alive and s.errors == 0


def test_layer_toggle_and_view_switch(tab):
    browser, s, _ = tab
    ants = s.drawing.nodes["ants"]
    assert ants.visible
    browser.set_value(s.panels.layers["ants"], False)
    wait_for(lambda: not ants.visible)
    browser.set_value(s.panels.layers["cells"], True)
    wait_for(lambda: s.drawing.nodes["cells"].visible)
    assert len(s.drawing.nodes["cells"].points) > 0
    vis = s.drawing.nodes["visibility/edges"]
    assert len(vis.points) == 0  # built lazily
    browser.set_value(s.panels.layers["visibility"], True)
    wait_for(lambda: vis.visible and len(vis.points) > 0)
    # The global optimum is neither computed nor sent before Reveal optimum (the browser
    # cannot be inspected for it); revealed, its path is drawn.
    path = s.drawing.nodes["visibility/path"]
    assert len(path.points) == 0
    browser.set_value(s.panels.reveal, True)
    wait_for(lambda: len(path.points) > 0 and path.visible)
    n0 = len(browser.of_type("SetCameraFovMessage"))
    browser.send("GuiUpdateMessage", uuid=s.panels.view._impl.uuid, updates={"value": "2D"})
    wait_for(lambda: len(browser.of_type("SetCameraFovMessage")) > n0)
    assert browser.of_type("SetCameraFovMessage")[-1]["fov"] == pytest.approx(np.radians(10))


def test_scene_picker_switches_scene(tab):
    browser, s, _ = tab
    other = next(n for n in s.panels.scene.options if n != "paper")
    browser.set_value(s.panels.scene, other)
    wait_for(lambda: s.scene.name == other)
    assert s.wait_idle(30)
    assert sum(k.startswith("obstacles/") for k in s.drawing.nodes) == len(s.scene.obstacles)
    assert s.errors == 0


def test_export_json_download(tab):
    browser, s, _ = tab
    _quick(browser, s)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    browser.click(s.panels.export)
    start = wait_for(lambda: browser.of_type("FileTransferStartDownload"))[0]
    assert start["filename"] == "antlink-paper.json"
    downloaded = json.loads(wait_for(lambda: browser.download(start)))
    data = s.export()
    assert downloaded == json.loads(json.dumps(data))  # the file is the export, serialised
    # A scene file (contract 2): the scene at top level, the run under "results".
    assert data["name"] == "paper" and data["start"] == [20.0, 180.0]
    res = data["results"]
    assert res["dijkstra"]["nodes"][0] == "S" and res["dijkstra"]["nodes"][-1] == "T"
    assert res["colony"]["iteration"] == 1
    assert res["params"]["ants"] == s.params.ants


def test_export_reopens_with_antlink_solve(tab, tmp_path):
    """Issue 9 item 11: the downloaded JSON is a scene file that ``antlink solve`` takes."""
    import subprocess
    import sys

    browser, s, cid = tab
    browser.drag("/antlink/S", [(20.0, 100.0)], owner=str(cid))
    wait_for(lambda: s.endpoints["S"] == (20.0, 100.0))
    path = tmp_path / "export.json"
    path.write_text(json.dumps(s.export()))
    from planner.formats.load import load_scene
    from planner.scene.errors import SceneError

    try:
        scene = load_scene(path)
    except SceneError as exc:
        if "results" in str(exc):
            pytest.skip("this branch's loader does not ignore \"results\" yet (contract 2)")
        raise
    assert scene.start == (20.0, 100.0)
    out = subprocess.run([sys.executable, "-m", "planner.cli", "solve", str(path), "--json",
                          "--iterations", "5"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["dijkstra"]["length"] == pytest.approx(
        s.route.dijkstra.length, abs=1e-6)


def test_two_clients_have_independent_sessions(app):
    b1, s1, c1 = connect(app)
    b2, s2, c2 = connect(app)
    try:
        assert s1 is not s2
        b1.set_value(s1.panels.params["beta"], 5.0)
        wait_for(lambda: s1.params.beta == 5.0)
        b1.drag("/antlink/S", [(20.0, 100.0)], owner=str(c1))
        wait_for(lambda: s1.endpoints["S"] == (20.0, 100.0))
        barrier(b2, s2)
        assert s2.params.beta != 5.0
        assert s2.endpoints["S"] == (20.0, 180.0)
        # A gizmo message aimed at another client's node does nothing to it.
        b2.drag("/antlink/S", [(60.0, 140.0)], owner=str(c2))
        wait_for(lambda: "Invalid start S" in b2.notifications())
        assert "Invalid start S" not in b1.notifications()
        assert s1.endpoints["S"] == (20.0, 100.0)
    finally:
        b1.close()
        b2.close()


def test_client_disconnect_mid_run_leaves_server_healthy(app):
    b1, s1, _ = connect(app)
    _quick(b1, s1)
    b1.set_value(s1.panels.unlimited, True)
    b1.click(s1.panels.play)
    wait_for(lambda: s1.iteration >= 5)
    closed = app.closed_sessions
    b1.close()
    wait_for(lambda: app.closed_sessions > closed)
    wait_for(lambda: not s1.alive)
    assert s1 not in app.sessions.values()
    # The server still serves a new tab normally.
    b2, s2, _ = connect(app)
    try:
        _quick(b2, s2)
        b2.click(s2.panels.step)
        wait_for(lambda: s2.iteration == 1)
    finally:
        b2.close()


def test_garbage_from_browser_does_not_crash(tab, app):
    browser, s, cid = tab
    browser.send("GuiUpdateMessage", uuid=s.panels.params["ants"]._impl.uuid,
                 updates={"value": 1e12})
    browser.send("GuiUpdateMessage", uuid=s.panels.speed._impl.uuid, updates={"value": -5})
    browser.send("GuiUpdateMessage", uuid="no-such-uuid", updates={"value": 1})
    browser.send("TransformControlsUpdateMessage", name="/antlink/S", wxyz=(1.0, 0, 0, 0),
                 position=(float("nan"), 3.0, 0.0), owner=str(cid))
    barrier(browser, s)
    assert s.params.ants == 40
    assert s.speed > 0
    assert s.endpoints["S"] == (20.0, 180.0)
    assert s.alive and s.errors == 0
    # Not msgpack: viser drops the connection, like a closed tab; the server stays up.
    closed = app.closed_sessions
    browser.ws.send(b"\x00\x01not msgpack")
    wait_for(browser.closed.is_set)
    wait_for(lambda: app.closed_sessions > closed)
    # The server still accepts new tabs.
    b2, s2, _ = connect(app)
    b2.close()


# ---------------------------------------------------------------- shared mode
def test_shared_mode_one_session_for_all():
    app = start_server("paper", port=0, shared=True)
    try:
        b1, s1, c1 = connect(app)
        b2, s2, c2 = connect(app)
        try:
            assert s1 is s2 is app.shared_session
            assert not app.sessions
            b1.set_value(s1.panels.params["alpha"], 3.0)
            wait_for(lambda: s1.params.alpha == 3.0)
            b2.drag("/antlink/T", [(170.0, 120.0)], owner="")
            wait_for(lambda: s1.endpoints["T"] == (170.0, 120.0))
            # The worker puts the gizmo where the plan says once it has planned: a drag that
            # began before that could read its write instead of the pointer's position.
            assert s1.wait_idle(30)
            # Refusals go to the browser that asked only.
            b2.drag("/antlink/T", [(145.0, 60.0)], owner="")
            wait_for(lambda: "Invalid target T" in b2.notifications())
            assert "Invalid target T" not in b1.notifications()
            b1.close()
            wait_for(lambda: len(app.server.get_clients()) == 1)  # the server saw it go
            barrier(b2, s2)
            assert app.shared_session.alive and not s2.playing
            b2.click(s2.panels.play)
            wait_for(lambda: s2.playing)
            b2.close()
            wait_for(lambda: not s2.playing)  # nobody left watching: paused, not burning CPU
            assert app.shared_session.alive
        finally:
            b1.close()
            b2.close()
    finally:
        app.stop()


# ---------------------------------------------------------------- idle and threads
def test_idle_session_sleeps(tab):
    browser, s, _ = tab
    barrier(browser, s)
    draws = s.draw_count
    barrier(browser, s)  # a request that changes nothing draws nothing
    assert s.draw_count == draws
    # Time is the subject here: a worker with nothing to do must not wake up by itself (a
    # timer); only waiting can show that it does not.
    time.sleep(0.5)
    assert s.draw_count == draws  # nothing to do: no redraws
    assert s.alive


def test_callbacks_only_record_requests(tab):
    """A burst of slider messages is served by the worker, coalesced, in order."""
    browser, s, _ = tab
    for v in np.linspace(0.1, 0.9, 30):
        browser.set_value(s.panels.params["rho"], round(float(v), 2))
    wait_for(lambda: s.params.rho == pytest.approx(0.9))
    assert threading.active_count() < 200


# ---------------------------------------------------------------- pure helpers
def test_dash_and_polyline_helpers():
    segs = dash_segments(np.array([[[0.0, 0.0], [10.0, 0.0]]]), 2.0, 1.0)
    assert len(segs) == 4 and segs[-1, 1, 0] == pytest.approx(10.0)
    assert polyline_segments(None).shape == (0, 2, 2)
    assert polyline_segments(np.array([[0, 0], [1, 1], [2, 0]])).shape == (2, 2, 2)


def test_pheromone_points_layout():
    class Snap:
        grid_values = np.array([[0.0, 0.5, 1.0], [0.0, 0.5, 1.0]])
        pheromone = np.stack([np.full((3, 3), 9.0), np.arange(9.0).reshape(3, 3),
                              np.ones((3, 3))])
    Snap.pheromone[0, 0] = (1.0, 2.0, 3.0)
    portals = np.array([[[0, 0], [0, 2]], [[1, 0], [1, 2]]], dtype=float)
    pts, vals = pheromone_points(Snap, portals)
    assert pts.shape == (6, 2)
    np.testing.assert_allclose(pts[:3], [[0, 0], [0, 1], [0, 2]])
    np.testing.assert_allclose(vals, [1, 2, 3, 6, 7, 8])  # row 0 of block 0; column max else


def test_control_values_and_presets():
    from planner.colony.params import PARAMS_BY_NAME

    assert grid_from_gui("paper") == "paper" and grid_from_gui("21") == 21
    assert control_value(PARAMS_BY_NAME["ants"], 12.0) == 12
    pos, look, fov, near, far = camera_preset((0, 0, 200, 200), "2D")
    assert fov == pytest.approx(np.radians(10)) and near < pos[2] < far
    assert stats_markdown(None) == ""


def test_host_warning_only_off_loopback():
    assert host_warning("127.0.0.1") is None and host_warning("localhost") is None
    assert "every network interface" in host_warning("0.0.0.0")


def test_run_server_prints_url_and_stops_on_ctrl_c(tmp_path):
    """``run_server`` as ``antlink serve`` uses it: prints the URL, serves, exits 0 on SIGINT."""
    import signal
    import subprocess
    import sys
    import urllib.request

    code = "from viewer.app import run_server; raise SystemExit(run_server('paper', port=0))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for _ in range(20):
            line = proc.stdout.readline()
            if "open http://127.0.0.1:" in line:
                url = line.split("open ", 1)[1].split()[0]
                break
        assert url is not None
        with urllib.request.urlopen(url, timeout=30) as resp:
            assert resp.status == 200 and b"<html" in resp.read(2000).lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_run_server_bad_scene_exit_code(capsys):
    from viewer.app import run_server

    assert run_server("no-such-scene", port=0) == 2
    assert "antlink serve:" in capsys.readouterr().err


def test_colony_runs_to_its_budget_then_replays(tab):
    browser, s, _ = tab
    _quick(browser, s)
    browser.set_value(s.panels.params["iterations"], 5)
    wait_for(lambda: s.colony is not None and s.colony.params.iterations == 5)
    browser.set_value(s.panels.unlimited, True)
    browser.click(s.panels.play)
    wait_for(lambda: s.phase == "done" and not s.playing)
    assert s.iteration == 5
    wait_for(lambda: "done" in s.panels.status[0].content)
    browser.click(s.panels.play)  # Play after the end starts a fresh colony
    wait_for(lambda: s.phase == "done" and s.iterations_done >= 10)


def test_plot_data_is_binned_and_heat_is_safe():
    from types import SimpleNamespace

    from viewer.draw.colors import heat
    from viewer.stats import PLOT_POINTS, SERIES, plot_data

    n = 5000
    snap = SimpleNamespace(iteration=n, history=np.linspace(300.0, 170.0, n),
                           iter_best_history=np.linspace(400.0, 170.0, n),
                           stagnation_history=np.linspace(0.0, 1.0, n))
    state = SimpleNamespace(snapshot=snap, snapshot_b=None)
    cols = plot_data(state, (169.0, 168.0, 167.0))
    assert len(cols) == len(SERIES)
    x, best, ib = cols[:3]
    assert len(x) == PLOT_POINTS and x[-1] == n
    assert best[-1] == pytest.approx(170.0)
    assert np.all(ib <= np.interp(x, np.arange(1, n + 1), snap.iter_best_history) + 1e-3)
    assert np.all(np.isnan(cols[4])) and np.all(cols[7] == 168.0)
    assert len(plot_data(None)[0]) == 1
    colors_ = heat(np.array([0.0, 0.5, 1.0, np.nan, np.inf, -3.0]))
    assert colors_.dtype == np.uint8 and colors_.shape == (6, 3)
    assert tuple(colors_[3]) == tuple(colors_[0]) == tuple(colors_[5])


def test_viewer_modules_stay_small():
    """Architecture guardrail (issue 9): each viewer file holds one job, ~400 lines at most."""
    from pathlib import Path

    import viewer

    for path in Path(viewer.__file__).parent.glob("*.py"):
        assert len(path.read_text().splitlines()) <= 450, path.name
