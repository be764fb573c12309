"""Property tests of the geometry against an independent brute-force visibility graph.

Random scenes of axis-aligned boxes on a grid whose sides either sit inset in their cell or
reach its border, so neighbours share edges, face each other across a gap (offset edges), or
meet corner to corner. Gaps run from 0 to 1e-2 of the field: at most 1e-11 they are too
narrow to pass (closed, like touching obstacles), from 1e-7 up they are open. S and T sit in
free space, on obstacle edges or on obstacle vertices. Every scene is also solved as a scaled
and shifted copy (1e-6 .. 1e6): the answers must be the same, scaled.

The oracle: nodes S, T and every obstacle vertex, edges every pair whose segment stays out
of the obstacles' interiors (shrunk by 1e-12 of the field, so a point on an edge that rounding
put 1e-16 inside still counts as on it), networkx Dijkstra. Closed gaps are filled in the
oracle's obstacles (each box grown to its cell border, and a small square over a point where
two corners meet), which is what "behave like touching obstacles" means.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from planner.colony.colony import run_colony
from planner.colony.params import ColonyParams
from planner.freespace.build import build_free_space
from planner.scene.errors import SceneError
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route
from tests.support.helpers import path_is_free
from tests.test_degenerate import check_cells

SIZE = 100.0
CLOSED = (0.0, 1e-13, 1e-11)
OPEN = (1e-7, 1e-5, 1e-3, 1e-2)
COPIES = ((1e-6, 0.0), (1e-3, 3.5), (1e3, -40.0), (1e6, 100.0))


def boxes(rng: np.random.Generator, k: int, gap: float) -> list[tuple[float, ...]]:
    """Boxes in a k x k grid; each side is inset or reaches gap/2 from its cell border."""
    cell = SIZE / k
    out = []
    for i in range(k):
        for j in range(k):
            if rng.random() < 0.35:
                continue
            lo = np.array([i, j]) * cell
            reach = rng.random(4) < 0.5  # left, bottom, right, top
            inset = rng.uniform(0.1, 0.3, 4) * cell
            x0 = lo[0] + (gap / 2 if reach[0] and i > 0 else inset[0])
            y0 = lo[1] + (gap / 2 if reach[1] and j > 0 else inset[1])
            x1 = lo[0] + cell - (gap / 2 if reach[2] and i < k - 1 else inset[2])
            y1 = lo[1] + cell - (gap / 2 if reach[3] and j < k - 1 else inset[3])
            out.append((x0, y0, x1, y1))
    return out


def endpoint(rng: np.random.Generator, rects: list[tuple[float, ...]], union,
             closed: bool) -> list[float]:
    """A free point, a point on an obstacle edge, or an obstacle vertex.

    Not in a closed gap: a point there is walled in by two obstacles that count as touching.
    """
    polys = [box(*r) for r in rects]
    while True:
        kind = rng.random()
        if rects and kind < 0.5:
            i = int(rng.integers(len(rects)))
            x0, y0, x1, y1 = rects[i]
            corners = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            c = int(rng.integers(4))
            a, b = corners[c], corners[(c + 1) % 4]
            p = a + (rng.random() if kind < 0.35 else 0.0) * (b - a)
            others = [q for j, q in enumerate(polys) if j != i]
            if closed and any(q.distance(Point(p)) < 1e-6 * SIZE for q in others):
                continue
            return p.tolist()
        p = rng.uniform(0, SIZE, 2)
        if union is None or not union.covers(Point(p)):
            return p.tolist()


def oracle(rects, rel_gap: float, k: int, s, t) -> float:
    """Shortest S-T length by brute force: all-pairs visibility among every vertex."""
    cell = SIZE / k
    gap = rel_gap * SIZE
    closed = rel_gap in CLOSED

    def snap(v: float) -> float:
        """A too-narrow gap is no gap: sides (and S/T on them) move to the cell border."""
        border = round(v / cell) * cell
        return border if closed and abs(v - border) <= gap else v

    s, t = tuple(map(snap, s)), tuple(map(snap, t))
    if s == t:
        return 0.0
    polys = [box(*map(snap, r)) for r in rects]
    if closed:  # two corners meeting at a point close it too
        pts = [p for q in polys for p in q.exterior.coords[:-1]]
        seen: dict[tuple[float, float], int] = {}
        for p in pts:
            seen[p] = seen.get(p, 0) + 1
        polys += [Point(p).buffer(1e-9 * SIZE, cap_style="square") for p, n in seen.items()
                  if n > 1]
    union = shapely.unary_union(polys) if polys else None
    core = union.buffer(-1e-12 * SIZE, join_style="mitre") if union is not None else None
    nodes = [tuple(s), tuple(t)] + [p for q in polys for p in q.exterior.coords[:-1]]
    nodes = list(dict.fromkeys(nodes))
    g = nx.Graph()
    g.add_nodes_from(range(len(nodes)))
    ii, jj = np.triu_indices(len(nodes), 1)
    arr = np.array(nodes)
    segs = shapely.linestrings(np.stack([arr[ii], arr[jj]], axis=1))
    free = np.ones(len(segs), dtype=bool) if core is None or core.is_empty else \
        ~shapely.relate_pattern(segs, core, "T********")
    # Inside the field: along a wall is fine, through a wall impossible (all points are in).
    for a, b in zip(ii[free], jj[free]):
        g.add_edge(int(a), int(b), weight=math.dist(nodes[a], nodes[b]))
    try:
        return nx.dijkstra_path_length(g, 0, 1)
    except nx.NetworkXNoPath:
        return math.inf


def make(rects, s, t, scale: float = 1.0, shift: float = 0.0):
    def tf(p):
        return [p[0] * scale + shift * SIZE * scale, p[1] * scale + shift * SIZE * scale]

    obstacles = [[tf((x0, y0)), tf((x1, y0)), tf((x1, y1)), tf((x0, y1))]
                 for x0, y0, x1, y1 in rects]
    return scene_from_dict({"name": "p", "bounds": tf((0, 0)) + tf((SIZE, SIZE)),
                            "obstacles": obstacles, "start": tf(s), "target": tf(t)},
                           source="prop.json")


def solve(scene):
    fs = build_free_space(scene)
    return fs, plan_route(fs, scene.start, scene.target)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(CLOSED + OPEN), st.integers(0, 3))
def test_random_touching_scenes_match_an_independent_visibility_graph(seed, gap, copy):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 5))
    rects = boxes(rng, k, gap * SIZE)
    union = shapely.unary_union([box(*r) for r in rects]) if rects else None
    s, t = (endpoint(rng, rects, union, gap in CLOSED),
            endpoint(rng, rects, union, gap in CLOSED))
    try:
        scene = make(rects, s, t)
    except SceneError as exc:
        # Only corner-to-corner contact at exactly zero gap is refused (a zero-width gap).
        assert gap == 0.0 and "single point" in str(exc)
        return
    fs, route = solve(scene)
    want = oracle(rects, gap, k, scene.start, scene.target)
    if not route.reachable:
        assert want == math.inf
        return
    assert want < math.inf
    for path in (route.dijkstra.path, route.corridor.path, route.global_opt.path):
        assert path_is_free(scene, path)
        assert path[0].tolist() == list(scene.start) and path[-1].tolist() == list(scene.target)
    glob, corr, dij = route.global_opt.length, route.corridor.length, route.dijkstra.length
    slack = 1e-9 * SIZE
    assert glob <= corr + slack and corr <= dij + slack
    assert glob == pytest.approx(want, rel=1e-9, abs=1e-7 * SIZE)

    # The same scene scaled and shifted: the same answers, scaled.
    scale, shift = COPIES[copy]
    moved = make(rects, s, t, scale, shift)
    fs2, again = solve(moved)
    assert again.reachable
    # The same link lines (their order may differ where two have the same length).
    assert len(fs2.links) == len(fs.links)
    assert np.allclose(np.sort(np.hypot(*(fs2.links[:, 1] - fs2.links[:, 0]).T)) / scale,
                       np.sort(np.hypot(*(fs.links[:, 1] - fs.links[:, 0]).T)), atol=1e-7 * SIZE)
    for a, b in ((again.dijkstra, route.dijkstra), (again.corridor, route.corridor),
                 (again.global_opt, route.global_opt)):
        assert a.length / scale == pytest.approx(b.length, rel=1e-7, abs=1e-7 * SIZE)
    assert path_is_free(moved, again.global_opt.path)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(CLOSED + OPEN))
def test_colony_lies_between_corridor_and_dijkstra(seed, gap):
    rng = np.random.default_rng(seed)
    rects = boxes(rng, 3, gap * SIZE)
    union = shapely.unary_union([box(*r) for r in rects]) if rects else None
    s, t = (endpoint(rng, rects, union, gap in CLOSED),
            endpoint(rng, rects, union, gap in CLOSED))
    try:
        scene = make(rects, s, t)
    except SceneError:
        return
    _, route = solve(scene)
    if not route.reachable or route.start == route.target:  # S == T: the colony's own tests
        return
    params = ColonyParams(ants=8, iterations=15, seed=seed % 1000)
    aco = run_colony(route.start, route.target, route.portals, scene.obstacles, params)
    slack = 1e-9 * SIZE
    assert route.global_opt.length <= route.corridor.length + slack
    assert route.corridor.length <= aco["length"] + slack
    assert aco["length"] <= route.dijkstra.length + slack


def test_gap_of_one_micrometre_is_passable_and_one_picometre_is_closed():
    # Two 3 m squares corner to corner in a 10 m field; S-T runs through the gap.
    for gap, passable in ((1e-6, True), (1e-2, True), (1e-12, False)):
        a = [[2, 2], [5, 2], [5, 5], [2, 5]]
        b = [[5 + gap, 5 + gap], [8, 5 + gap], [8, 8], [5 + gap, 8]]
        for scale in (1.0, 1e-90, 1e6, 1e90):  # within the loader's range (contract 1)
            data = {"name": "g", "bounds": [0, 0, 10 * scale, 10 * scale],
                    "obstacles": [[[x * scale, y * scale] for x, y in o] for o in (a, b)],
                    "start": [1 * scale, 9 * scale], "target": [9 * scale, 1 * scale]}
            scene = scene_from_dict(data, source="gap.json")
            _, route = solve(scene)
            through = math.dist((1, 9), (9, 1))
            around = math.dist((1, 9), (2, 2)) + math.dist((2, 2), (9, 1))  # or by (8, 8)
            assert route.global_opt.length / scale == pytest.approx(
                through if passable else around, rel=1e-9)
            assert route.corridor.length / scale == pytest.approx(route.global_opt.length
                                                                  / scale, rel=1e-6)
            assert path_is_free(scene, route.global_opt.path)


def test_offset_edges_closer_than_rounding_behave_like_a_shared_edge():
    a = [[2, 2], [5, 2], [5, 6], [2, 6]]
    for gap in (1e-14, 1e-12, 1e-10):
        b = [[5 + gap, 4], [8, 4], [8, 8], [5 + gap, 8]]
        scene = scene_from_dict({"name": "g", "bounds": [0, 0, 10, 10], "obstacles": [a, b],
                                 "start": [6, 1], "target": [4, 9]}, source="gap.json")
        _, route = solve(scene)
        shared = scene_from_dict({"name": "g", "bounds": [0, 0, 10, 10],
                                  "obstacles": [a, [[5, 4], [8, 4], [8, 8], [5, 8]]],
                                  "start": [6, 1], "target": [4, 9]}, source="shared.json")
        _, want = solve(shared)
        assert route.global_opt.length == pytest.approx(want.global_opt.length, rel=1e-9)
        assert route.corridor.length == pytest.approx(want.corridor.length, rel=1e-9)


def test_segment_helper_sanity():
    # The oracle's core test: a segment along an edge is free, one through a box is not.
    core = box(0, 0, 1, 1).buffer(-1e-12 * SIZE, join_style="mitre")
    assert not LineString([(0, 0), (1, 0)]).relate_pattern(core, "T********")
    assert LineString([(0, 0), (1, 1)]).relate_pattern(core, "T********")


@pytest.mark.parametrize("seed", range(12))
def test_random_hulls_with_vertices_a_small_gap_off_a_wall(seed):
    # Random convex obstacles, some vertex of each pushed 1e-8.5..1e-3 (relative) off a wall:
    # before the 180-degree rule probed short of the walls, most such scenes raised.
    rng = np.random.default_rng(seed)
    hulls = []
    for _ in range(rng.integers(1, 6)):
        pts = rng.uniform(0, 200, 2) + rng.normal(size=(rng.integers(3, 8), 2)) * 25
        i, axis = rng.integers(len(pts)), rng.integers(2)
        g = 200 * 10 ** rng.uniform(-8.5, -3)
        pts[i, axis] = g if rng.random() < 0.5 else 200 - g
        hulls.append(shapely.MultiPoint(np.clip(pts, 0, 200)).convex_hull)
    parts = shapely.get_parts(shapely.unary_union(hulls))
    obstacles = [[list(map(float, q)) for q in p.exterior.coords[:-1]] for p in parts
                 if p.geom_type == "Polygon" and not p.interiors]
    data = {"name": "w", "bounds": [0, 0, 200, 200], "obstacles": obstacles,
            "start": [1e-3, 1e-3], "target": [200 - 1e-3, 200 - 1e-3]}
    try:
        scene = scene_from_dict(data, source="wall-gap.json")
    except SceneError:
        pytest.skip("the random obstacles are degenerate or cover an endpoint")
    fs, route = solve(scene)
    check_cells(scene, fs)
    if route.reachable:
        assert path_is_free(scene, route.global_opt.path)
        assert route.global_opt.length <= route.corridor.length * (1 + 1e-12)
