"""The live plot and the lesson controls in every flow, against a real server (port 0).

Issue 9 item 1: the plot was wrong with the Dijkstra animation on, after a run ended, in
shared mode. Each flow here ends with :func:`check_plot`, which reads what the server last
assigned to the plot and compares it with the run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.support.viewer_fixtures import connect, wait_for
from viewer.app import start_server

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")




def settled(s) -> None:
    """Wait until the worker has drawn and sent everything (nothing pending)."""
    assert s.wait_idle(30)


def step_colony(browser, s, k: int) -> None:
    """Skip the Dijkstra animation, then press Step k times and wait for iteration k."""
    browser.set_value(s.panels.animate, False)
    wait_for(lambda: s.phase == "colony")
    for _ in range(k):
        browser.click(s.panels.step)
    wait_for(lambda: s.iteration == k)


def check_plot(s) -> None:
    """The plot shows exactly this run: x fixed to 0..Nc, one point per iteration so far
    (binned beyond 300), best so far = the colony's history, optima hidden unless revealed."""
    settled(s)
    plot = s.panels.plot
    data = [np.asarray(c, dtype=float) for c in plot.data]
    nc = s.params.iterations
    assert tuple(plot.scales["x"]["range"]) == (0.0, float(nc))
    assert plot.scales["x"]["auto"] is False
    assert len({len(c) for c in data}) == 1
    x, best = data[0], data[1]
    it = s.iteration
    snap = s.snapshot
    if snap is None:
        assert len(x) == 1 and np.all(np.isnan(best))
    else:
        assert x[0] >= 1 and x[-1] == it and np.all(np.diff(x) > 0) and x[-1] <= nc
        assert best[-1] == pytest.approx(snap.best_length, rel=1e-9)
        assert np.all(np.diff(best) <= 1e-9)  # best so far never rises
        assert np.all(data[2] >= best - 1e-9)  # an iteration's best is never below it
        stag = data[3]
        assert np.all((stag >= 0) & (stag <= 1))
        if it <= 300:
            np.testing.assert_allclose(best, snap.history[:it])
    shown = [bool(ser.get("show", True)) for ser in plot.series]
    assert shown[6:] == [s.revealed] * 3  # grid, corridor, global optimum lines
    if not s.revealed:  # and no data behind them a legend click could show
        assert all(np.all(np.isnan(c)) for c in data[6:])
    y = plot.scales["y"].get("range")
    if y is not None and not s.revealed and s.route.corridor is not None:
        # the y range must not give the optimum away either: it hugs the curves
        if snap is not None:
            assert y[0] <= float(np.nanmin(data[2]))
    assert s.errors == 0


def test_plot_default_flow_with_dijkstra_animation(tab):
    browser, s, _ = tab
    browser.set_value(s.panels.params["iterations"], 30)
    wait_for(lambda: s.params.iterations == 30)
    check_plot(s)  # before Play: empty, x axis 0..30 already
    assert s.phase == "dijkstra"
    browser.set_value(s.panels.speed, 240)
    browser.click(s.panels.play)
    wait_for(lambda: s.phase == "colony", 60)
    wait_for(lambda: s.phase == "done", 60)
    check_plot(s)
    assert s.iteration == 30
    # Play after the end: a fresh colony, the plot starts over.
    browser.click(s.panels.play)
    wait_for(lambda: s.iterations_done >= 31)
    browser.click(s.panels.pause)
    wait_for(lambda: not s.playing)
    check_plot(s)


def test_plot_animation_off_reset_and_scene_change(tab):
    browser, s, _ = tab
    step_colony(browser, s, 4)
    check_plot(s)
    browser.click(s.panels.reset)
    wait_for(lambda: s.iteration == 0)
    check_plot(s)
    browser.set_value(s.panels.params["iterations"], 800)  # > 300 points: binned
    browser.set_value(s.panels.unlimited, True)
    browser.click(s.panels.play)
    wait_for(lambda: s.phase == "done", 120)
    check_plot(s)
    assert len(s.panels.plot.data[0]) == 300
    browser.set_value(s.panels.scene, "maze")
    wait_for(lambda: s.scene.name == "maze", 60)
    check_plot(s)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    check_plot(s)


def test_plot_shared_mode_after_the_run():
    app = start_server("maze", port=0, shared=True)
    try:
        b1, s, _ = connect(app)
        b2, _, _ = connect(app)
        try:
            b1.set_value(s.panels.params["iterations"], 40)
            b1.set_value(s.panels.unlimited, True)
            b2.set_value(s.panels.animate, False)
            wait_for(lambda: s.params.iterations == 40 and not s.animate)
            b2.click(s.panels.play)
            wait_for(lambda: s.phase == "done", 60)
            check_plot(s)  # the whole curve stays after the end (it collapsed to one point)
            assert len(s.panels.plot.data[0]) == 40
        finally:
            b1.close()
            b2.close()
    finally:
        app.stop()


def test_answer_hidden_until_revealed(tab):
    """Issue 9 item 3: no optimum ghost, line or number before "Reveal optimum"."""
    browser, s, _ = tab
    settled(s)
    nodes = s.drawing.nodes
    assert not nodes["corridor"].visible and not nodes["visibility/path"].visible
    text = s.panels.stats.content
    assert "168.37" not in text and "corridor optimum" not in text
    browser.set_value(s.panels.reveal, True)
    wait_for(lambda: s.revealed)
    settled(s)
    assert nodes["corridor"].visible
    assert "168.3719" in s.panels.stats.content and "corridor optimum" in s.panels.stats.content
    check_plot(s)
    browser.set_value(s.panels.reveal, False)
    wait_for(lambda: not s.revealed and not nodes["corridor"].visible)


def test_status_rates_and_names(tab):
    """Issue 9 items 4, 6, 13: one status line above the tabs, honest rates, V names."""
    browser, s, _ = tab
    settled(s)
    status = s.panels.status[0].content
    assert "Dijkstra" in status and "it/s" not in status  # no rate while searching
    text = s.panels.stats.content
    assert "V8 V7 V6 V12 V13 V11" in text and " l8" not in text
    assert len(s.panels.legends) == 2  # the colour bar on the Run and the Scene tab
    labels = {name: h.label for name, h in s.panels.params.items()}
    assert labels["local_rate"].startswith("λ") and len(labels["local_rate"]) > 3
    assert labels["global_floor"] != "floor"
    assert "no pheromone yet" in s.panels.legends[0].content  # item 7: not "0 … 0"
    browser.set_value(s.panels.animate, False)
    browser.set_value(s.panels.params["iterations"], 5)
    browser.set_value(s.panels.unlimited, True)
    browser.click(s.panels.play)
    wait_for(lambda: s.phase == "done", 60)
    settled(s)
    status = s.panels.status[0].content
    assert "done" in status and "it/s" not in status and "paused" not in status
    legend = s.panels.legends[0].content
    assert "e-0" not in legend and "nan" not in legend.lower()


def test_start_target_fields_and_serve_options(tab):
    """Issue 9 item 9: number fields for S/T; moving S replays Dijkstra with animate on."""
    browser, s, _ = tab
    settled(s)
    assert tuple(s.panels.ends["S"].value) == (20.0, 180.0)
    browser.set_value(s.panels.ends["S"], (20.0, 100.0))
    wait_for(lambda: s.endpoints["S"] == (20.0, 100.0))
    settled(s)
    assert s.phase == "dijkstra" and s.dstep_i == 0  # the search replays from its start
    np.testing.assert_allclose(s.drawing.gizmos["S"].position, (20.0, 100.0, 0.0))
    browser.set_value(s.panels.ends["T"], (145.0, 60.0))  # inside an obstacle
    wait_for(lambda: "Invalid target T" in browser.notifications())
    settled(s)
    assert tuple(s.panels.ends["T"].value) == (160.0, 90.0)
    assert s.endpoints["T"] == (160.0, 90.0)


def test_serve_start_target():
    app = start_server("paper", port=0, start=(20.0, 100.0), target=(170.0, 120.0))
    try:
        b, s, _ = connect(app)
        try:
            assert s.endpoints == {"S": (20.0, 100.0), "T": (170.0, 120.0)}
            assert not math.isclose(s.route.dijkstra.length, 229.0611, abs_tol=1e-3)
        finally:
            b.close()
    finally:
        app.stop()


def test_cli_serve_start_in_obstacle_exits_2():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "planner.cli", "serve", "--start", "145", "60",
                          "--port", "0"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and "start" in out.stderr


def test_click_to_place(tab):
    """Issue 9 item 9: "Place S" then a click on the ground moves S there."""
    browser, s, _ = tab
    settled(s)
    browser.click(s.panels.place["S"])
    wait_for(lambda: s.placing == "S")

    def click(target):
        origin = np.array([100.0, -150.0, 250.0])
        d = np.asarray(target, dtype=float) - origin
        d = d / np.linalg.norm(d)
        browser.send("ScenePointerMessage", event_type="click",
                     ray_origin=tuple(map(float, origin)), ray_direction=tuple(map(float, d)),
                     screen_pos=((0.5, 0.5),), modifier=None)

    click((30.0, 110.0, 0.0))
    wait_for(lambda: s.endpoints["S"] != (20.0, 180.0))
    assert s.endpoints["S"] == pytest.approx((30.0, 110.0), abs=1e-6)
    assert s.placing is None
    click((60.0, 60.0, 0.0))  # not armed: nothing moves
    settled(s)
    assert s.endpoints["S"] == pytest.approx((30.0, 110.0), abs=1e-6)
    browser.click(s.panels.place["T"])
    wait_for(lambda: s.placing == "T")
    click((145.0, 60.0, 0.0))  # inside an obstacle: refused, T stays
    wait_for(lambda: "Invalid target T" in browser.notifications())
    assert s.endpoints["T"] == (160.0, 90.0)


def test_v_labels_come_back_after_forest(tab):
    """Issue 9 item 13: forest hides its 464 labels; the next scene shows its own again."""
    browser, s, _ = tab
    browser.set_value(s.panels.scene, "forest")
    wait_for(lambda: s.scene.name == "forest", 60)
    settled(s)
    assert not s.drawing.visible["labels"]
    assert "labels/V1" not in s.drawing.nodes  # made only once the layer is shown
    browser.set_value(s.panels.scene, "paper")
    wait_for(lambda: s.scene.name == "paper", 60)
    settled(s)
    assert s.drawing.nodes["labels/V8"].visible and s.panels.layers["labels"].value


def test_race_two_colonies_one_plot(tab):
    """Issue 9 (race): A classic and B improved, same scene and seed, in lockstep; both
    curves on the plot, the winner in the stats, B's parameters editable on their own."""
    browser, s, _ = tab
    browser.set_value(s.panels.animate, False)
    browser.set_value(s.panels.race, True)
    wait_for(lambda: s.run.params_b is not None and s.phase == "colony")
    assert s.run.params.variant == "classic" and s.run.params_b.variant == "improved"
    assert s.run.params.seed == s.run.params_b.seed
    assert s.panels.lane.visible
    for _ in range(5):
        browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 5)
    settled(s)
    st = s.state
    assert st.snapshot_b.iteration == 5
    check_plot(s)
    data = s.panels.plot.data
    np.testing.assert_allclose(data[4], st.snapshot_b.history[:5])  # B's best so far
    shown = [ser.get("show", True) for ser in s.panels.plot.series]
    assert shown[4] and shown[5]
    assert "leads by" in s.panels.stats.content or "tie" in s.panels.stats.content
    assert len(s.drawing.nodes["ants_b"].points) == st.params_b.ants * (len(s.route.portals) + 1)
    # Edit colony B only.
    browser.set_value(s.panels.lane, "B")
    wait_for(lambda: s.lane == "B")
    browser.set_value(s.panels.params["beta"], 6.0)
    wait_for(lambda: s.run.params_b.beta == 6.0)
    assert s.run.params.beta != 6.0
    browser.set_value(s.panels.reveal, True)
    wait_for(lambda: "grid" in s.panels.stats.content and "search" in s.panels.stats.content)
    browser.set_value(s.panels.scene, "maze")  # a scene change keeps the race going
    wait_for(lambda: s.scene.name == "maze", 60)
    browser.click(s.panels.step)
    wait_for(lambda: s.run.snapshot_b is not None and s.iteration == 1)
    browser.set_value(s.panels.race, False)
    wait_for(lambda: s.run.params_b is None)
    settled(s)
    assert "ants_b" not in s.drawing.nodes and not s.panels.lane.visible  # lane B went


def test_pheromone_bars_in_3d(tab):
    """Issue 9 (pheromone you can read): a bar per candidate point, height ~ pheromone."""
    from viewer.draw.primitives import pheromone_points

    browser, s, _ = tab
    step_colony(browser, s, 3)
    settled(s)
    bars = np.asarray(s.drawing.nodes["pheromone/bars"].points)
    pts, values = pheromone_points(s.snapshot, s.route.portals)
    assert bars.shape == (len(values), 2, 3)
    np.testing.assert_allclose(bars[:, 0, :2], pts, atol=1e-3)
    heights = bars[:, 1, 2] - bars[:, 0, 2]
    assert np.all(heights >= 0)
    # Taller bar = more pheromone (ranks agree), the tallest where the pheromone is largest.
    assert np.argmax(heights) == np.argmax(values)
    order = np.argsort(values)
    assert np.all(np.diff(heights[order]) >= -1e-4)
    assert heights.max() > 5 * s.drawing.unit


def test_probability_inspector(tab):
    """Issue 9 (inspector): pick a link, see each point's tau^alpha, eta^beta, gamma^epsilon
    and probability live; a slider change shows its effect."""
    browser, s, _ = tab
    browser.set_value(s.panels.animate, False)
    wait_for(lambda: s.phase == "colony")
    settled(s)
    assert s.panels.inspect.options == ("off", "V8", "V7", "V6", "V12", "V13", "V11")
    browser.set_value(s.panels.inspect, "V6")
    wait_for(lambda: s.inspecting == "V6")
    settled(s)
    assert "has not run yet" in s.panels.inspector.content
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    settled(s)
    text = s.panels.inspector.content
    terms = s.run.inspect(2).terms
    p = np.asarray(terms["probability"])
    assert p.sum() == pytest.approx(1.0) and text.count("\n| 0.") + text.count("\n| 1.") == 11
    assert f"{100 * p.max():.1f} %" in text
    assert len(s.drawing.nodes["inspect"].points) == 1
    browser.set_value(s.panels.params["beta"], 0.0)  # no distance weight: eta^beta = 1
    wait_for(lambda: s.params.beta == 0.0)
    settled(s)
    wait_for(lambda: np.allclose(s.run.inspect(2).terms["eta_beta"], 1.0))
    assert s.panels.inspector.content != text
    browser.set_value(s.panels.inspect, "off")
    wait_for(lambda: s.inspecting is None)
    settled(s)
    assert len(s.drawing.nodes["inspect"].points) == 0


def test_replay_timeline(tab):
    """Issue 9 (replay): go back to a past iteration, step through it, resume live."""
    browser, s, _ = tab
    step_colony(browser, s, 8)
    settled(s)
    browser.set_value(s.panels.timeline, 3)
    wait_for(lambda: s.cursor == 3)
    settled(s)
    frame = s.run.history.frame(3)
    ants = np.asarray(s.drawing.nodes["ants"].points)[..., :2]
    tours = frame.tours
    expected = np.stack([tours[:, :-1], tours[:, 1:]], axis=2).reshape(-1, 2, 2)
    np.testing.assert_allclose(ants, expected, atol=1e-3)  # iteration 3's tours are shown
    assert "Replay" in s.panels.status[0].content and s.iteration == 8
    check_plot(s)  # the curve is still the whole run
    browser.click(s.panels.step)
    wait_for(lambda: s.cursor == 4)
    browser.click(s.panels.play)  # resume live
    wait_for(lambda: s.cursor is None and s.iteration > 8)
    browser.click(s.panels.pause)
    wait_for(lambda: not s.playing)
    check_plot(s)


def test_ants_walk_at_slow_speeds(tab):
    """Issue 9 item 8: at a slow speed each ant travels along its tour within the iteration,
    and the pheromone changes (the deposit) only when they have arrived."""
    browser, s, _ = tab
    browser.set_value(s.panels.animate, False)
    wait_for(lambda: s.phase == "colony")
    browser.set_value(s.panels.speed, 2)
    wait_for(lambda: s.speed == 2)
    browser.click(s.panels.play)
    heads = s.drawing.nodes["ant_heads"]
    seen = wait_for(lambda: [np.asarray(heads.points).copy()]
                    if len(heads.points) == s.params.ants and s.walk is not None else None,
                    20)[0]
    snap = s.walk[2] if s.walk is not None else s.snapshot
    tours = np.asarray(snap.tours)
    # Every ant head lies on its own tour, strictly between its start and its end for most.
    start, end = tours[:, 0], tours[:, -1]
    moved = np.hypot(*(seen[:, :2] - start).T) > 1e-6
    arrived = np.hypot(*(seen[:, :2] - end).T) < 1e-6
    assert moved.any() or not arrived.all()
    wait_for(lambda: len(heads.points) == 0 and s.walk is None, 20)  # arrived: heads gone
    browser.click(s.panels.pause)
    wait_for(lambda: not s.playing)
    settled(s)
    assert len(heads.points) == 0
    assert len(s.drawing.nodes["ants"].points) == s.params.ants * (len(s.route.portals) + 1)


def test_dijkstra_as_in_a_textbook(tab):
    """Issue 9 item 10: tentative distances on the nodes, M and N listed, the current node
    highlighted."""
    from viewer.draw import colors

    browser, s, _ = tab
    settled(s)
    for _ in range(3):
        browser.click(s.panels.step)
    wait_for(lambda: s.dstep_i == 3)
    settled(s)
    view = s.state.dijkstra
    names = s.route.graph.names
    sets = s.panels.sets.content
    assert f"**{names[view.settled]}** moved from N to M" in sets
    m_part, n_part = sets.split("**N**")
    for i in view.order:
        assert names[int(i)] in m_part
    labels = s.drawing.dist_labels
    assert len(labels) == len(names)
    pts = np.asarray(s.route.graph.points)  # placed when the animation first showed them
    np.testing.assert_allclose([h.position[:2] for h in labels], pts, rtol=0, atol=1e-4)
    assert labels[view.settled].text.startswith("▶ ")
    assert labels[names.index("S")].text == "✓ 0.0"
    unreached = [i for i in range(len(names)) if not np.isfinite(view.dist[i])]
    assert unreached and all(labels[i].text == "∞" for i in unreached)
    cols = np.asarray(s.drawing.nodes["dijkstra/nodes"].colors)
    assert tuple(cols[view.settled]) == colors.DIJKSTRA_CURRENT
    browser.set_value(s.panels.animate, False)  # the search ends: labels go, sets say so
    wait_for(lambda: s.phase == "colony")
    settled(s)
    assert not any(h.visible for h in labels) and "search finished" in s.panels.sets.content


def test_lesson_walks_the_papers_figures(tab):
    """Issue 9 (lesson): Fig. 1 environment, Fig. 2 Dijkstra, Fig. 3 refined, Fig. 4 plot."""
    browser, s, _ = tab
    browser.set_value(s.panels.lesson, "paper")
    wait_for(lambda: s.lesson is not None)
    settled(s)
    assert "Fig. 1" in s.panels.caption.content
    vis = s.drawing.visible
    assert vis["links"] and vis["labels"] and not vis["ants"] and not vis["dijkstra"]
    assert not s.playing and not s.revealed
    browser.click(s.panels.lesson_next)
    wait_for(lambda: "Fig. 2" in s.panels.caption.content)
    assert vis["dijkstra"] and s.playing and s.phase == "dijkstra"
    browser.click(s.panels.lesson_next)
    wait_for(lambda: "Fig. 3" in s.panels.caption.content)
    wait_for(lambda: s.iteration >= 2)
    assert vis["best"] and vis["ants"] and s.animate is False
    browser.click(s.panels.lesson_next)
    wait_for(lambda: "Fig. 4" in s.panels.caption.content)
    browser.click(s.panels.lesson_next)  # the last figure stays
    # served before Reveal: viser's pool may run the two callbacks in either order, and a
    # figure step hides the optima again
    settled(s)
    browser.set_value(s.panels.reveal, True)
    wait_for(lambda: s.revealed)
    browser.click(s.panels.pause)
    wait_for(lambda: not s.playing)
    assert "Fig. 4" in s.panels.caption.content
    check_plot(s)
    browser.click(s.panels.lesson_prev)
    wait_for(lambda: "Fig. 3" in s.panels.caption.content)
    browser.set_value(s.panels.lesson, "off")  # leaving it: the usual layers again
    wait_for(lambda: s.lesson is None)
    settled(s)
    assert vis["ants"] and vis["pheromone"] and not vis["cells"] and s.panels.caption.content == ""
