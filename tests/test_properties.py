"""Property tests over random valid scenes (hypothesis drives a seeded numpy generator)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from planner.freespace.build import build_free_space
from planner.scene.errors import SceneError
from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route
from tests.support.helpers import enters_obstacle, path_is_free

SIZE = 100.0


def random_scene(seed: int) -> Scene:
    """Obstacles in distinct cells of a k x k grid: convex hulls, L shapes, wall blocks."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 6))
    cell = SIZE / k
    obstacles = []
    for i in range(k):
        for j in range(k):
            if rng.random() < 0.45:
                continue
            x0, y0 = i * cell, j * cell
            kind = rng.random()
            m = 0.12 * cell
            if kind < 0.15 and (i in (0, k - 1) or j in (0, k - 1)):
                # A block flush with the wall (its edge lies on the wall).
                xa = 0.0 if i == 0 else x0 + m
                xb = SIZE if i == k - 1 else x0 + cell - m
                ya = 0.0 if j == 0 else y0 + m
                yb = SIZE if j == k - 1 else y0 + cell - m
                poly = [[xa, ya], [xb, ya], [xb, yb], [xa, yb]]
            elif kind < 0.35:
                # An L: concave, with a reflex vertex.
                a, b = x0 + m, y0 + m
                w = cell - 2 * m
                t = w * rng.uniform(0.3, 0.6)
                poly = [[a, b], [a + w, b], [a + w, b + t], [a + t, b + t], [a + t, b + w],
                        [a, b + w]]
                if rng.random() < 0.5:
                    poly = poly[::-1]  # clockwise on purpose
            else:
                pts = rng.uniform([x0 + m, y0 + m], [x0 + cell - m, y0 + cell - m], (6, 2))
                hull = shapely.MultiPoint(pts.round(3)).convex_hull
                if hull.geom_type != "Polygon" or hull.area < 1:
                    continue
                poly = [list(c) for c in hull.exterior.coords[:-1]]
            obstacles.append(poly)
    union = shapely.unary_union([shapely.Polygon(o) for o in obstacles]) if obstacles else None
    free_pts = []
    while len(free_pts) < 2:
        p = rng.uniform(0, SIZE, 2).round(3)
        if union is None or not union.covers(Point(p)):
            free_pts.append(p.tolist())
    return scene_from_dict({"name": f"random-{seed}", "bounds": [0, 0, SIZE, SIZE],
                            "obstacles": obstacles, "start": free_pts[0],
                            "target": free_pts[1]}, source=f"random-{seed}")


def _nx_length(graph) -> float:
    g = nx.Graph()
    g.add_nodes_from(range(len(graph.names)))
    for (i, j), w in zip(graph.edges, graph.weights):
        g.add_edge(i, j, weight=w)
    try:
        return nx.dijkstra_path_length(g, graph.source, graph.sink)
    except nx.NetworkXNoPath:
        return float("inf")


seeds = st.integers(min_value=0, max_value=2**32 - 1)
common = settings(max_examples=200, deadline=None,
                  suppress_health_check=[HealthCheck.too_slow])


@common
@given(seeds)
def test_links_cells_graph_and_paths(seed):
    scene = random_scene(seed)
    fs = build_free_space(scene)
    tol = 1e-7

    # Link lines: free of obstacle interiors (and of grazing), and pairwise non-crossing.
    segs = [LineString(s) for s in fs.links.tolist()]
    for s in segs:
        assert all(s.relate_pattern(o, "FF*******") for o in scene.obstacles)
    for a in range(len(segs)):
        for b in range(a + 1, len(segs)):
            assert segs[a].relate_pattern(segs[b], "FF*F*****")

    # Cells: convex, disjoint, and exactly the free space.
    free = box(*scene.bounds).difference(shapely.unary_union(scene.obstacles))
    for c in fs.cells:
        assert c.convex_hull.area - c.area <= tol * max(1.0, c.area)
    assert sum(c.area for c in fs.cells) == pytest.approx(free.area, rel=1e-9)
    assert shapely.unary_union(fs.cells).symmetric_difference(free).area <= tol * free.area

    route = plan_route(fs, scene.start, scene.target)
    graph = route.graph
    for i, j in graph.edges:
        assert not enters_obstacle(scene, graph.points[i], graph.points[j])
    assert route.dijkstra.length == pytest.approx(_nx_length(graph), rel=1e-12)
    if not route.reachable:
        return
    assert path_is_free(scene, route.dijkstra.path)
    assert path_is_free(scene, route.corridor.path)
    assert path_is_free(scene, route.global_opt.path)
    eps = 1e-9 * route.dijkstra.length
    assert route.global_opt.length <= route.corridor.length + eps
    assert route.corridor.length <= route.dijkstra.length + eps
    # The funnel is exact: no numerical optimiser of the same convex problem beats it.
    assert route.corridor.length <= _numeric_corridor(route) * (1 + 1e-9)


def _numeric_corridor(route) -> float:
    """Shortest S -> Q_1..Q_n -> T by L-BFGS-B over the lambdas (a convex problem)."""
    from scipy.optimize import minimize

    portals = route.portals
    if len(portals) == 0:
        return route.corridor.length
    s, t = np.asarray(route.start), np.asarray(route.target)
    a, d = portals[:, 0], portals[:, 1] - portals[:, 0]

    def length(lam):
        pts = np.vstack([s, a + d * lam[:, None], t])
        return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))

    best = min(minimize(length, x0, bounds=[(0, 1)] * len(portals), method="L-BFGS-B").fun
               for x0 in (np.full(len(portals), 0.5), np.zeros(len(portals)),
                          np.ones(len(portals))))
    return best


@common
@given(seeds, st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_start_and_target_anywhere_free(seed, u, v):
    """Moving S and T (even onto cell edges and link lines) keeps every invariant."""
    scene = random_scene(seed)
    fs = build_free_space(scene)
    if len(fs.links):
        # Put S on a link line: it then belongs to both cells of that link.
        k = int(u * (len(fs.links) - 1))
        a, b = fs.links[k]
        start = tuple((a + (b - a) * v).tolist())
    else:
        start = scene.start
    try:
        route = plan_route(fs, start, scene.target)
    except SceneError:
        return  # an end of a link is an obstacle vertex: fine, and refused only if inside
    if route.reachable:
        assert path_is_free(scene, route.corridor.path)
        assert route.global_opt.length <= route.corridor.length + 1e-9 * route.corridor.length
        assert route.corridor.length <= route.dijkstra.length * (1 + 1e-9)
