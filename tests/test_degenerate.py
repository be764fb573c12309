"""Degenerate geometry: points on boundaries, collinear vertices, touching, huge coordinates."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from planner.freespace.build import build_free_space
from planner.scene.errors import SceneError
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route
from tests.support.helpers import make_scene, paper_dict, path_is_free

SQUARE = [[4, 4], [6, 4], [6, 6], [4, 6]]


def check(scene, start=None, target=None):
    fs = build_free_space(scene)
    route = plan_route(fs, start or scene.start, target or scene.target)
    assert route.reachable
    for path in (route.dijkstra.path, route.corridor.path, route.global_opt.path):
        assert path_is_free(scene, path)
    assert route.global_opt.length <= route.corridor.length * (1 + 1e-12)
    assert route.corridor.length <= route.dijkstra.length * (1 + 1e-12)
    return route


@pytest.mark.parametrize("start", [(5, 4), (4, 5), (4, 4), (6, 6)])
def test_start_on_an_obstacle_edge_or_vertex(start):
    route = check(make_scene([SQUARE], start=start, target=(9, 1)))
    assert route.dijkstra.path[0].tolist() == list(start)


def test_target_on_a_vertex_behind_the_obstacle():
    route = check(make_scene([SQUARE], start=(1, 1), target=(6, 6)))
    # Straight along the diagonal would cut the square: the path wraps a corner.
    assert route.global_opt.length == pytest.approx(math.dist((1, 1), (6, 4)) + 2)


def test_straight_path_through_a_vertex_is_allowed():
    # S, the vertex (4, 4) and T are collinear; the path may graze the vertex.
    route = check(make_scene([[[4, 4], [6, 3], [6, 5]]], start=(1, 1), target=(3, 3)))
    assert route.global_opt.length == pytest.approx(math.dist((1, 1), (3, 3)))


def test_collinear_vertices_on_an_edge():
    obstacle = [[4, 4], [5, 4], [6, 4], [6, 6], [4, 6]]  # (5, 4) lies on the bottom edge
    route = check(make_scene([obstacle], start=(5, 1), target=(5, 9)))
    assert route.global_opt.length == pytest.approx(2 * math.dist((5, 1), (4, 4)) + 2)


def test_obstacles_sharing_an_edge_block_the_gap_between_them():
    left = [[2, 4], [5, 4], [5, 6], [2, 6]]
    right = [[5, 4], [8, 4], [8, 6], [5, 6]]  # shares the edge x = 5
    route = check(make_scene([left, right], start=(5, 1), target=(5, 9)))
    # No slipping along the shared edge: around one end, 2 + 2*dist.
    assert route.global_opt.length == pytest.approx(
        math.dist((5, 1), (2, 4)) + 2 + math.dist((2, 6), (5, 9)))


def test_obstacle_flush_with_a_wall_cannot_be_passed_along_the_wall():
    bar = [[0, 4], [7, 4], [7, 6], [0, 6]]
    route = check(make_scene([bar], start=(1, 1), target=(1, 9)))
    assert route.global_opt.length == pytest.approx(
        math.dist((1, 1), (7, 4)) + 2 + math.dist((7, 6), (1, 9)))


def test_wall_to_wall_obstacle_means_no_path():
    bar = [[0, 4], [10, 4], [10, 6], [0, 6]]
    scene = make_scene([bar], start=(1, 1), target=(1, 9))
    route = plan_route(build_free_space(scene), scene.start, scene.target)
    assert not route.reachable and route.corridor is None and route.global_opt is None
    assert route.dijkstra.length == math.inf


def test_vertex_touching_a_wall():
    diamond = [[0, 5], [3, 2], [6, 5], [3, 8]]
    check(make_scene([diamond], start=(1, 1), target=(1, 9)))
    # Along the wall, S and T see each other only through the zero-width pinch at (0, 5).
    route = check(make_scene([diamond], start=(0, 2), target=(0, 8)))
    assert route.global_opt.length == pytest.approx(6 + 6 * math.sqrt(2))


@pytest.mark.parametrize("offset,scale", [(1e6, 1.0), (1e6, 1e3), (-5e5, 0.01)])
def test_large_and_small_coordinates_scale_the_paper_answer(offset, scale):
    data = paper_dict()

    def tf(p):
        return [p[0] * scale + offset, p[1] * scale + offset]

    data["bounds"] = tf(data["bounds"][:2]) + tf(data["bounds"][2:])
    data["obstacles"] = [[tf(p) for p in o] for o in data["obstacles"]]
    data["links"] = [[tf(a), tf(b)] for a, b in data["links"]]
    data["start"], data["target"] = tf(data["start"]), tf(data["target"])
    scene = scene_from_dict(data, source="scaled")
    route = check(scene)
    assert route.dijkstra.names == ("S", "V8", "V7", "V6", "V12", "V13", "V11", "T")
    assert route.dijkstra.length == pytest.approx(229.0611436 * scale, rel=1e-9)
    assert route.corridor.length == pytest.approx(168.3719414 * scale, rel=1e-9)

    auto = dict(data)
    del auto["links"]
    check(scene_from_dict(auto, source="scaled-auto"))


def test_same_cell_start_and_target_is_a_straight_line():
    route = check(make_scene([SQUARE], start=(1, 1), target=(3, 1)))
    assert route.dijkstra.names == ("S", "T")
    assert route.corridor.length == pytest.approx(2.0)
    assert route.portals.shape == (0, 2, 2)


def test_moving_start_into_an_obstacle_is_refused():
    scene = make_scene([SQUARE])
    fs = build_free_space(scene)
    with pytest.raises(SceneError, match=r"start \(5, 5\) lies inside obstacle 1"):
        plan_route(fs, (5, 5), scene.target)
    with pytest.raises(SceneError, match="outside the bounds"):
        plan_route(fs, scene.start, (11, 5))


def test_free_space_with_no_obstacles():
    route = check(make_scene([], start=(1, 1), target=(9, 9)))
    assert route.dijkstra.names == ("S", "T")
    assert np.isclose(route.global_opt.length, math.dist((1, 1), (9, 9)))


def test_funnel_with_collinear_portals_sharing_an_endpoint():
    # In the maze the route crosses (40,158)-(0,158), then (40,162)-(40,200) and
    # (40,162)-(118,166): a zero-width funnel along x = 40 that must not be crossed early.
    from planner.formats.load import load_scene

    scene = load_scene("maze")
    route = check(scene)
    assert route.corridor.length == pytest.approx(route.global_opt.length, rel=1e-12)
    assert route.corridor.length == pytest.approx(680.8015688397, rel=1e-10)


@pytest.mark.parametrize("point", [(91.11108, 144.44446), (100, 140), (60, 160), (70, 155),
                                   (160, 135), (145, 40)])
def test_start_or_target_on_a_paper_obstacle_edge_has_a_global_optimum(point):
    # (91.11108, 144.44446) is the audit's reproducer: on O1's edge (100,140)-(60,160) but for
    # rounding; the global optimum came back None while Dijkstra had a route.
    from planner.formats.load import load_scene

    scene = load_scene("paper")
    fs = build_free_space(scene)
    for start, target in ((point, scene.target), (scene.start, point)):
        route = plan_route(fs, start, target)
        assert route.reachable and route.global_opt is not None
        assert path_is_free(scene, route.global_opt.path)
        assert route.global_opt.length <= route.corridor.length * (1 + 1e-12)
        assert route.corridor.length <= route.dijkstra.length * (1 + 1e-12)


def test_random_points_on_paper_edges_all_solve():
    from planner.formats.load import load_scene

    scene = load_scene("paper")
    fs = build_free_space(scene)
    rng = np.random.default_rng(8)
    for _ in range(60):
        o = scene.obstacles[rng.integers(len(scene.obstacles))]
        c = np.asarray(o.exterior.coords)
        i = rng.integers(len(c) - 1)
        p = tuple(np.round(c[i] + (c[i + 1] - c[i]) * rng.random(), 5).tolist())
        try:
            route = plan_route(fs, p, scene.target)
        except SceneError:
            continue  # rounding put it inside: refused with a message, fine
        assert route.global_opt is not None
        assert route.global_opt.length <= route.corridor.length * (1 + 1e-12)


@pytest.mark.parametrize("point", [(1, 1), (4, 4), (5, 4), (3, 3)])
def test_start_equal_to_target_is_length_zero_everywhere(point):
    # In a cell, on an obstacle vertex, on an obstacle edge, on a link line.
    scene = make_scene([SQUARE], start=point, target=point)
    fs = build_free_space(scene)
    for p in (point, tuple(fs.midpoints[0].tolist())):
        route = plan_route(fs, p, p)
        assert route.reachable
        assert route.dijkstra.length == 0.0
        assert route.corridor.length == 0.0
        assert route.global_opt.length == 0.0
        for path in (route.dijkstra.path, route.corridor.path, route.global_opt.path):
            assert np.all(path == np.asarray(p, dtype=float))


def test_obstacle_vertex_a_rounding_error_off_a_wall_is_a_pinch():
    # The vertex (1e-12, 5) is not on the wall x = 0, but closer than the tolerance: the gap
    # counts as closed (like the vertex touching the wall), and nothing crashes.
    diamond = [[1e-12, 5], [3, 2], [6, 5], [3, 8]]
    route = check(make_scene([diamond], start=(0, 2), target=(0, 8)))
    assert route.global_opt.length == pytest.approx(6 + 6 * math.sqrt(2))


@pytest.mark.parametrize("wave", [0.0, 8.0])
def test_fine_round_obstacle_keeps_its_global_optimum(wave):
    # A 300-gon (a circle, or wavy): big polygons are cut into pieces for the visibility
    # tests, and a cut's rounded vertex must not block a path along an edge it splits.
    a = 2 * np.pi * np.arange(300) / 300
    r = 60 + wave * np.sin(25 * a)
    ring = np.stack([100 + r * np.cos(a), 100 + r * np.sin(a)], 1).round(6).tolist()
    scene = make_scene([ring], start=(5, 5), target=(195, 195), bounds=(0, 0, 200, 200))
    route = check(scene)
    assert route.global_opt.length == pytest.approx(route.corridor.length, rel=1e-6)


def _square_by_a_wall(wall: str, g: float) -> list[list[float]]:
    """A 50 m square g from one wall (or from both walls of the lower-left corner)."""
    lo, hi = g, 50 + g
    x0, x1, y0, y1 = {"left": (lo, hi, 50, 100), "bottom": (50, 100, lo, hi),
                      "right": (200 - hi, 200 - lo, 50, 100),
                      "top": (50, 100, 200 - hi, 200 - lo), "corner": (lo, hi, lo, hi)}[wall]
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def check_cells(scene, fs) -> None:
    """Cells convex within the tolerance, covering the free space exactly, no overlaps."""
    tol = 1e-9 * 200
    for c in fs.cells:
        assert not c.interiors
        assert shapely.hausdorff_distance(c.exterior, c.convex_hull.exterior) <= 2 * tol
    free = box(*scene.bounds).difference(shapely.unary_union(scene.obstacles))
    cover = shapely.unary_union(fs.cells)
    assert free.symmetric_difference(cover).area <= tol * 200 * 4
    assert sum(c.area for c in fs.cells) == pytest.approx(free.area, rel=1e-9)


GAPS = [3e-9, 1e-8, 1e-7, 1e-6, 1e-5, 3e-5, 1e-4]


@pytest.mark.parametrize("gap", GAPS)
@pytest.mark.parametrize("wall", ["left", "bottom", "right", "top", "corner"])
def test_obstacle_a_small_gap_off_a_wall_keeps_the_gap_open(wall, gap):
    # Gaps a few tol wide: the 180-degree rule probed the free angle beyond the wall, read the
    # gap as blocked and pruned its link line, leaving a non-convex cell (a RuntimeError).
    g = gap * 200
    square = _square_by_a_wall(wall, g)
    start = (100, 5) if wall == "corner" else (5, 5)
    scene = make_scene([square], start=start, target=(195, 195), bounds=(0, 0, 200, 200))
    fs = build_free_space(scene)
    check_cells(scene, fs)
    check(scene)
    # A link line ends at each vertex next to the wall, across the gap.
    ends = {tuple(p) for p in fs.links.reshape(-1, 2).tolist()}
    near = [v for v in square if min(v[0], v[1], 200 - v[0], 200 - v[1]) < 1]
    assert near and all(tuple(v) in ends for v in near)


@pytest.mark.parametrize("gap", GAPS)
def test_diamond_vertex_a_small_gap_off_a_wall_keeps_the_gap_open(gap):
    diamond = [[gap * 200, 100], [50, 50], [100, 100], [50, 150]]
    scene = make_scene([diamond], start=(5, 5), target=(195, 195), bounds=(0, 0, 200, 200))
    fs = build_free_space(scene)
    check_cells(scene, fs)
    check(scene)
    assert (gap * 200, 100) in {tuple(p) for p in fs.links.reshape(-1, 2).tolist()}


@pytest.mark.parametrize("height", [1e-6, 1.5e-6, 2e-6, 3e-6, 5e-6, 1e-5])
def test_needle_triangle_cells_stay_convex(height):
    # The apex's free angle is pi plus ~2 height / 90: a fixed 1e-7 rad slack let it through
    # without a link although it dents the cell by several tol.
    needle = [[10, 100], [190, 100 + height / 2], [100, 100 + height]]
    scene = make_scene([needle], start=(100, 5), target=(100, 195), bounds=(0, 0, 200, 200))
    fs = build_free_space(scene)
    check_cells(scene, fs)
    check(scene)
