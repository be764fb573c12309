"""The viewer's drawing without a server: a recording fake of viser's scene API.

``FakeScene`` has the ``add_*`` methods the drawing calls; each returns a ``FakeHandle`` that
records every assignment (``updates``) and whether it was removed, so the tests see what the
browser would be sent: which nodes are made, which are updated in place, which go.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planner.colony.params import ColonyParams
from planner.runs.problem import problem_for
from planner.runs.run import Run
from planner.scene.edit import add_obstacle
from viewer.draw.drawing import Drawing
from viewer.draw.layers import MAX_AUTO_LABELS, ROOT

SQUARE = [(90.0, 90.0), (110.0, 90.0), (110.0, 110.0), (90.0, 110.0)]


class FakeHandle:
    """A scene node: its creation props as attributes; assignments recorded in ``updates``."""

    def __init__(self, scene: FakeScene, kind: str, name: str, props: dict[str, Any]) -> None:
        object.__setattr__(self, "scene", scene)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "updates", [])
        object.__setattr__(self, "removed", False)
        object.__setattr__(self, "visible", props.pop("visible", True))
        for key, value in props.items():
            object.__setattr__(self, key, value)

    def __setattr__(self, key: str, value: Any) -> None:
        assert not self.removed, f"{self.name}: assigned {key} after its removal"
        self.updates.append(key)
        object.__setattr__(self, key, value)

    def remove(self) -> None:
        assert not self.removed, f"{self.name} removed twice"
        object.__setattr__(self, "removed", True)
        self.scene.live.pop(self.name)


class FakeScene:
    """The part of viser's ``SceneApi`` the drawing uses; ``created`` lists every node made."""

    def __init__(self) -> None:
        self.created: list[FakeHandle] = []
        self.live: dict[str, FakeHandle] = {}

    def _make(self, kind: str, name: str, **props: Any) -> FakeHandle:
        assert name.startswith(ROOT + "/"), name
        old = self.live.get(name)
        if old is not None:  # viser replaces a node re-added under its name
            old.remove()
        handle = FakeHandle(self, kind, name, props)
        self.live[name] = handle
        self.created.append(handle)
        return handle

    def add_line_segments(self, name: str, points: Any, colors: Any, **kw: Any) -> FakeHandle:
        assert np.asarray(points).shape[1:] == (2, 3) and len(colors) == len(points)
        return self._make("segments", name, points=points, colors=colors, **kw)

    def add_point_cloud(self, name: str, points: Any, colors: Any, **kw: Any) -> FakeHandle:
        return self._make("cloud", name, points=points, colors=colors, **kw)

    def add_mesh_simple(self, name: str, vertices: Any, faces: Any, **kw: Any) -> FakeHandle:
        return self._make("mesh", name, vertices=vertices, faces=faces, **kw)

    def add_label(self, name: str, text: str, **kw: Any) -> FakeHandle:
        return self._make("label", name, text=text, **kw)

    def add_transform_controls(self, name: str, **kw: Any) -> FakeHandle:
        return self._make("gizmo", name, **kw)

    def add_icosphere(self, name: str, **kw: Any) -> FakeHandle:
        return self._make("ball", name, **kw)

    def remove_by_name(self, name: str) -> None:
        for key in [k for k in self.live if k == name or k.startswith(name + "/")]:
            self.live[key].remove()

    def made(self, name: str) -> int:
        """How many nodes were ever made under this exact name."""
        return sum(h.name == name for h in self.created)


def consistent(drawing: Drawing, scene: FakeScene) -> None:
    """Every handle the drawing keeps is a live node of the scene, under its own name."""
    for key, handle in drawing.nodes.items():
        assert not handle.removed, key
        assert scene.live[handle.name] is handle, key


@pytest.fixture(scope="module")
def paper():
    return problem_for("paper")


def drawn(problem: Any) -> tuple[Drawing, FakeScene]:
    api = FakeScene()
    drawing = Drawing(api)
    assert drawing.build_scene(problem.scene, problem.free_space)
    return drawing, api


def run_on(problem: Any, race: bool = False) -> Run:
    scene = problem.scene
    params = ColonyParams(ants=6, iterations=20)
    return Run(problem.free_space, scene.start, scene.target, params, animate=True,
               params_b=replace(params, variant="classic") if race else None)


def test_a_scene_is_drawn_once_then_updated_in_place(paper):
    drawing, api = drawn(paper)
    consistent(drawing, api)
    names = [h.name for h in api.created]
    assert len(names) == len(set(names))  # every node made once
    assert sum(k.startswith("obstacles/") for k in drawing.nodes) == len(paper.scene.obstacles)
    assert "ants_b" not in drawing.nodes  # no race: no lane B
    run = run_on(paper)
    drawing.set_route(run.route, revealed=False)
    made = len(api.created)  # now with the distance labels
    ants, best = drawing.nodes["ants"], drawing.nodes["best"]
    state = run.state
    for _ in range(3):  # Dijkstra steps
        state = run.advance()
        drawing.set_dijkstra(state.route, state.dijkstra, finished=False)
    assert drawing.nodes["dijkstra/tree"].updates.count("points") >= 3
    assert any(label.text for label in drawing.dist_labels)
    state = run.skip_dijkstra()
    for _ in range(3):
        state = run.advance()
        lo, hi = drawing.set_snapshot(state.snapshot, state.route.portals)
        assert lo <= hi
    assert len(api.created) == made  # nothing re-added: only assigned
    assert drawing.nodes["ants"] is ants and drawing.nodes["best"] is best
    n = len(state.route.portals)
    assert len(ants.points) == run.params.ants * (n + 1)
    assert len(best.points) == n + 1
    assert ants.updates.count("points") >= 3
    drawing.set_walk(state.snapshot, 0.5)
    assert len(drawing.nodes["ant_heads"].points) == run.params.ants
    drawing.clear_walk()
    assert len(drawing.nodes["ant_heads"].points) == 0
    consistent(drawing, api)


def test_a_new_scene_removes_the_old_nodes(paper):
    drawing, api = drawn(paper)
    old = dict(drawing.nodes)
    maze = problem_for("maze")
    assert drawing.build_scene(maze.scene, maze.free_space)
    assert all(h.removed for h in old.values())  # the whole tree went
    consistent(drawing, api)
    assert sum(k.startswith("obstacles/") for k in drawing.nodes) == len(maze.scene.obstacles)
    assert set(drawing.nodes) >= {"ground", "links", "ants", "best", "S", "T/ball"}
    assert not set(drawing.nodes) & {k for k in old if k.startswith("labels/V")} - {
        f"labels/V{k + 1}" for k in range(len(maze.free_space.midpoints))}


def test_an_edit_redraws_in_place(paper):
    drawing, api = drawn(paper)
    ground, meshes = drawing.nodes["ground"], drawing.layers["obstacles"]
    edited = add_obstacle(paper.scene, SQUARE)
    problem = problem_for(edited)
    before = len(api.created)
    assert not drawing.build_scene(edited, problem.free_space, keep=True)  # an edit
    assert drawing.nodes["ground"] is ground and not ground.removed
    new = [h for h in api.created[before:] if h.kind == "mesh"]
    assert [h.name for h in new] == [f"{ROOT}/obstacles/e1"]  # only the new obstacle
    assert all(not h.removed for h in meshes)  # the others kept
    assert drawing.layers["obstacles"] == meshes + new
    consistent(drawing, api)
    # The same nodes as a fresh drawing of the edited scene.
    fresh, _ = drawn(problem)
    assert sorted(drawing.nodes) == sorted(fresh.nodes)
    for key in ("links", "midpoints", "cells"):
        np.testing.assert_array_equal(drawing.nodes[key].points, fresh.nodes[key].points)


def test_labels_follow_the_link_count(paper):
    drawing, api = drawn(paper)
    n = len(paper.free_space.midpoints)
    assert drawing.layer_keys["labels"] == [f"labels/V{k + 1}" for k in range(n)]
    assert drawing.nodes["labels/V8"].text == "V8"
    edited = add_obstacle(paper.scene, SQUARE)
    problem = problem_for(edited)
    drawing.build_scene(edited, problem.free_space, keep=True)
    mids = np.asarray(problem.free_space.midpoints)
    assert len(mids) != n
    assert drawing.layer_keys["labels"] == [f"labels/V{k + 1}" for k in range(len(mids))]
    for k, m in enumerate(mids):
        np.testing.assert_allclose(drawing.nodes[f"labels/V{k + 1}"].position[:2], m, atol=1e-4)
    consistent(drawing, api)
    # Hidden: an edit back moves no label until the layer is shown again.
    drawing.set_layer("labels", False)
    assert not any(drawing.nodes[k].visible for k in drawing.layer_keys["labels"])
    moved = {k: drawing.nodes[k].updates.count("position") for k in drawing.layer_keys["labels"]}
    drawing.build_scene(paper.scene, paper.free_space, keep=True)
    assert all(drawing.nodes[k].updates.count("position") == c for k, c in moved.items())
    drawing.set_layer("labels", True)
    assert drawing.layer_keys["labels"] == [f"labels/V{k + 1}" for k in range(n)]
    assert all(drawing.nodes[k].visible for k in drawing.layer_keys["labels"])
    consistent(drawing, api)


def dense(count: int) -> tuple[Any, Any]:
    """A field of ``count`` short parallel link lines and no obstacles."""
    x = np.linspace(10.0, 190.0, count)
    links = np.stack([np.stack([x, np.full(count, 90.0)], 1),
                      np.stack([x, np.full(count, 110.0)], 1)], axis=1)
    scene = SimpleNamespace(bounds=(0.0, 0.0, 200.0, 200.0), obstacles=(),
                            start=(5.0, 5.0), target=(195.0, 195.0))
    return scene, SimpleNamespace(links=links, midpoints=links.mean(axis=1), cells=())


def test_many_links_hide_their_labels_until_shown():
    scene, free_space = dense(MAX_AUTO_LABELS + 1)
    api = FakeScene()
    drawing = Drawing(api)
    drawing.build_scene(scene, free_space)
    assert not drawing.visible["labels"]
    assert not any(k.startswith("labels/") for k in drawing.nodes)  # made when first shown
    drawing.set_layer("labels", True)
    assert len(drawing.layer_keys["labels"]) == MAX_AUTO_LABELS + 1
    assert all(drawing.nodes[k].visible for k in drawing.layer_keys["labels"])
    small, small_space = dense(5)
    drawing.build_scene(small, small_space)  # the user's choice is kept
    assert drawing.visible["labels"] and len(drawing.layer_keys["labels"]) == 5
    consistent(drawing, api)


def test_lane_b_appears_and_goes_with_a_race(paper):
    drawing, api = drawn(paper)
    run = run_on(paper, race=True)
    drawing.set_route(run.route)
    drawing.set_layer("best", False)  # lane B follows the checkboxes like lane A
    state = run.skip_dijkstra()
    state = run.advance()
    assert state.snapshot_b is not None
    drawing.set_snapshot(state.snapshot, state.route.portals, state.snapshot_b)
    ants_b, best_b = drawing.nodes["ants_b"], drawing.nodes["best_b"]
    assert api.live[f"{ROOT}/ants_b"] is ants_b
    assert len(ants_b.points) == run.params_b.ants * (len(state.route.portals) + 1)
    assert ants_b.visible and not best_b.visible and not drawing.nodes["best"].visible
    assert "ants_b" in drawing.layer_keys["ants"] and "best_b" in drawing.layer_keys["best"]
    state = run.advance()
    drawing.set_snapshot(state.snapshot, state.route.portals, state.snapshot_b)
    assert drawing.nodes["ants_b"] is ants_b and api.made(f"{ROOT}/ants_b") == 1  # in place
    drawing.set_snapshot(state.snapshot, state.route.portals)  # the race is over
    assert ants_b.removed and best_b.removed
    assert "ants_b" not in drawing.nodes and f"{ROOT}/ants_b" not in api.live
    assert not drawing.nodes["ants"].removed
    drawing.set_snapshot(state.snapshot, state.route.portals, state.snapshot_b)  # again
    assert api.made(f"{ROOT}/ants_b") == 2
    drawing.clear_colony()  # a new route: no lane B until the race draws again
    assert "ants_b" not in drawing.nodes
    assert len(drawing.nodes["ants"].points) == 0
    consistent(drawing, api)


def test_layers_and_reveal_reach_every_node_of_a_layer(paper):
    drawing, api = drawn(paper)
    run = run_on(paper)
    drawing.set_route(run.route, revealed=False)
    assert not drawing.nodes["corridor"].visible and not drawing.nodes["visibility/path"].visible
    drawing.set_revealed(True)
    assert drawing.nodes["corridor"].visible
    assert not drawing.nodes["visibility/path"].visible  # its layer is off by default
    drawing.set_layer("dijkstra", False)
    assert drawing.dist_labels and all(
        not drawing.nodes[k].visible for k in drawing.layer_keys["dijkstra"])
    drawing.set_layer("obstacles", False)
    assert not any(h.visible for h in drawing.layers["obstacles"])
    drawing.set_endpoint("S", (30.0, 40.0), valid=False)
    assert drawing.gizmos["S"].position == (30.0, 40.0, 0.0)
    assert drawing.nodes["S/ball"].color != drawing.nodes["T/ball"].color
    consistent(drawing, api)


def test_corridor_nodes_come_with_the_first_k_run_and_go_with_the_scene(paper):
    from viewer.draw.corridors import LAYER, MAX_K

    drawing, api = drawn(paper)
    scene = paper.scene
    run = Run(paper.free_space, scene.start, scene.target,
              ColonyParams(ants=5, iterations=10, corridors=3), animate=False)
    drawing.set_route(run.route)
    drawing.set_corridors(run.state)  # no corridor search yet: nothing made
    assert not any(k.startswith(f"{LAYER}/") for k in drawing.nodes)
    state = run.advance()
    drawing.set_corridors(state)  # its first iteration: made now, K at most MAX_K
    assert sum(k.startswith(f"{LAYER}/") for k in drawing.nodes) == 2 * MAX_K + 1
    made = len(api.created)
    state = run.advance()
    drawing.set_corridors(state)
    assert len(api.created) == made  # updated in place
    nodes = drawing.nodes
    for k in range(3):
        assert len(nodes[f"{LAYER}/{k}"].points) > 0
        assert nodes[f"{LAYER}/{k}/label"].visible
        assert nodes[f"{LAYER}/{k}/label"].text.startswith(f"#{k} ")
    assert not nodes[f"{LAYER}/3/label"].visible
    drawing.set_corridors(SimpleNamespace(corridors=None, route=state.route))  # K = 1 again
    assert all(len(nodes[f"{LAYER}/{k}"].points) == 0 for k in range(MAX_K))
    maze = problem_for("maze")
    drawing.build_scene(maze.scene, maze.free_space)
    assert nodes[f"{LAYER}/winner"].removed
    assert not any(k.startswith(f"{LAYER}/") for k in drawing.nodes)
    consistent(drawing, api)
