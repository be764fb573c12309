"""The viewer with K > 1 corridors (issue 11), against a real server (port 0)."""

from __future__ import annotations

import pytest

from tests.support.viewer_fixtures import wait_for
from viewer.draw.corridors import LAYER, MAX_K, corridor_label

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning")


def test_k_slider_runs_competing_corridors_and_marks_the_winner(tab):
    browser, s, _ = tab
    assert "corridors" in s.panels.params  # generated from the declaration
    browser.set_value(s.panels.animate, False)
    wait_for(lambda: s.phase == "colony")
    browser.set_value(s.panels.params["iterations"], 16)
    browser.set_value(s.panels.params["ants"], 5)
    browser.set_value(s.panels.params["corridors"], 4)
    wait_for(lambda: s.run.params.corridors == 4 and s.run.search is not None)
    for _ in range(16):
        browser.click(s.panels.step)
    wait_for(lambda: s.phase == "done", 60)
    assert s.wait_idle(30)
    search = s.state.corridors
    assert search is not None and search.done and len(search.corridors) == 4
    assert sum(search.alive) == 1
    nodes = s.drawing.nodes
    for k in range(4):  # every corridor drawn and labelled, the winner marked
        assert len(nodes[f"{LAYER}/{k}"].points) > 0
        label = nodes[f"{LAYER}/{k}/label"]
        assert label.visible and label.text.startswith(f"#{k} ")
    leader = search.leader
    assert "winner" in nodes[f"{LAYER}/{leader}/label"].text
    assert len(nodes[f"{LAYER}/winner"].points) == len(search.best.best_path) - 1
    for k in range(4, MAX_K):
        assert len(nodes[f"{LAYER}/{k}"].points) == 0 and not nodes[f"{LAYER}/{k}/label"].visible
    # back to the paper's single corridor: the layer empties
    browser.set_value(s.panels.params["corridors"], 1)
    wait_for(lambda: s.run.params.corridors == 1 and s.run.search is None)
    browser.click(s.panels.step)
    wait_for(lambda: s.iteration == 1)
    assert s.wait_idle(30)
    assert all(len(nodes[f"{LAYER}/{k}"].points) == 0 for k in range(MAX_K))
    assert len(nodes[f"{LAYER}/winner"].points) == 0
    assert s.errors == 0


def test_out_of_range_k_is_refused(tab):
    browser, s, _ = tab
    before = s.params
    browser.set_value(s.panels.params["corridors"], 99)  # declared range [1, 16]
    wait_for(lambda: "Invalid parameter" in browser.notifications())
    assert s.params == before and s.run.search is None
    assert s.alive and s.errors == 0


def test_corridor_label_texts():
    assert corridor_label(2, None, True, False, False) == "#2"


def test_corridors_survive_a_scene_change(tab):
    browser, s, _ = tab
    browser.set_value(s.panels.animate, False)
    wait_for(lambda: s.phase == "colony")
    browser.set_value(s.panels.params["ants"], 5)
    browser.set_value(s.panels.params["corridors"], 3)
    wait_for(lambda: s.run.search is not None)
    browser.click(s.panels.step)
    wait_for(lambda: s.state.corridors is not None and s.state.corridors.iteration == 1)
    browser.set_value(s.panels.scene, "maze")  # a new scene: every node is made again
    wait_for(lambda: s.scene.name == "maze", 60)
    wait_for(lambda: s.phase == "colony", 60)
    browser.click(s.panels.step)
    wait_for(lambda: s.state.corridors is not None and s.state.corridors.iteration == 1, 60)
    assert s.wait_idle(30)
    nodes = s.drawing.nodes
    assert all(len(nodes[f"{LAYER}/{k}"].points) > 0 for k in range(3))
    assert len(nodes[f"{LAYER}/winner"].points) > 0
    assert s.errors == 0
