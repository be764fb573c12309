"""The paper's scene: the published route, length, graph, and the exact optima."""

from __future__ import annotations

import json
import math

import pytest

from planner.formats.load import load_scene
from planner.freespace.build import build_free_space
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route
from tests.support.helpers import paper_dict, path_is_free, polyline_length

PUBLISHED_EDGES = """S-V1 S-V8 V1-V2 V1-V8 V1-V15 V2-V3 V2-V15 V3-V4 V4-V5 V5-V6 V5-V12 V6-V7
V6-V12 V7-V8 V7-V9 V8-V9 V9-V10 V10-V19 V11-V13 V11-V20 V11-T V12-V13 V13-V14 V14-V16 V14-V17
V15-V16 V16-V17 V17-V18 V18-V19 V19-V20 V20-T""".split()


@pytest.fixture(scope="module")
def paper():
    scene = load_scene("paper")
    fs = build_free_space(scene)
    return scene, fs, plan_route(fs, scene.start, scene.target)


def _edge_names(graph):
    return {frozenset((graph.names[i], graph.names[j])) for i, j in graph.edges}


def test_published_route_and_length(paper):
    _, _, route = paper
    assert route.dijkstra.names == ("S", "V8", "V7", "V6", "V12", "V13", "V11", "T")
    assert route.dijkstra.length == pytest.approx(229.0611, abs=1e-4)
    assert [k + 1 for k in route.link_ids] == [8, 7, 6, 12, 13, 11]


def test_graph_holds_the_31_published_edges_and_the_two_the_figure_omits(paper):
    _, fs, route = paper
    edges = _edge_names(route.graph)
    published = {frozenset(e.split("-")) for e in PUBLISHED_EDGES}
    assert len(published) == 31
    assert published <= edges
    assert edges - published == {frozenset(("V10", "V20")), frozenset(("V11", "V14"))}
    assert len(fs.cells) == 17


def test_optima_agree_and_beat_dijkstra(paper):
    scene, _, route = paper
    assert route.corridor.length == pytest.approx(route.global_opt.length, rel=1e-12)
    assert route.corridor.length < 229.0611
    assert route.corridor.length == pytest.approx(polyline_length(route.corridor.path))
    assert route.global_opt.length == pytest.approx(polyline_length(route.global_opt.path))
    assert path_is_free(scene, route.corridor.path)
    assert path_is_free(scene, route.global_opt.path)
    # The taut string wraps O1 at (100, 140) and O3 at (140, 100).
    assert route.global_opt.path.tolist() == [[20, 180], [100, 140], [140, 100], [160, 90]]
    assert route.corridor.length == pytest.approx(
        math.dist((20, 180), (100, 140)) + math.dist((100, 140), (140, 100))
        + math.dist((140, 100), (160, 90)))


def test_moving_start_reattaches_without_rebuilding_links(paper):
    scene, fs, _ = paper
    links_before = fs.links.copy()
    route = plan_route(fs, (20, 100), (180, 20))
    assert (fs.links == links_before).all()
    assert route.reachable
    assert route.global_opt.length <= route.corridor.length + 1e-9
    assert route.corridor.length <= route.dijkstra.length + 1e-9


def test_automatic_links_on_the_paper_obstacles():
    data = paper_dict()
    del data["links"]
    scene = scene_from_dict(data, source="paper-auto")
    fs = build_free_space(scene)
    route = plan_route(fs, scene.start, scene.target)
    assert fs.automatic
    assert 10 <= len(fs.links) <= 20
    assert route.reachable
    assert path_is_free(scene, route.dijkstra.path)
    # Same obstacles: the global optimum does not depend on the links.
    assert route.global_opt.length == pytest.approx(168.3719413699, rel=1e-9)
    assert route.global_opt.length <= route.corridor.length + 1e-9 <= \
        route.dijkstra.length + 2e-9


def test_paper_file_round_trips():
    scene = load_scene("paper")
    again = scene_from_dict(json.loads(json.dumps(scene.to_dict())), source="again")
    assert again.links == scene.links
    assert [o.equals(p) for o, p in zip(again.obstacles, scene.obstacles)] == [True] * 4
