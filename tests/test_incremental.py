"""An edited scene's free space built from its base's equals one built from scratch.

``build_free_space(edited, base=old)`` (and ``problem_for(edited, base=old_problem)``) reuse
the base's answers where the edit cannot have changed them (``planner.freespace.linkmemo``). Random
scenes (grid scenes with hulls, L shapes and wall blocks; box scenes whose neighbours touch or
face each other across gaps from 0 to 1e-2, closed below 1e-11) get random edits: an obstacle
added, moved (near or onto a neighbour, off the wall), deleted, or one vertex moved; chains of
edits reuse a reused memo. Links, cells, the link graph and the Dijkstra route must be
bit-identical to a fresh build.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.formats.load import load_scene
from planner.freespace import frame
from planner.freespace.build import FreeSpace, build_free_space
from planner.runs.problem import problem_for
from planner.scene.errors import SceneError
from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route
from tests.test_geometry_props import CLOSED, OPEN, boxes, make
from tests.test_properties import random_scene


def assert_same(inc: FreeSpace, full: FreeSpace) -> None:
    """Every public part of two free spaces is the same, to the bit."""
    assert inc.automatic == full.automatic
    assert inc.links.tobytes() == full.links.tobytes()
    assert inc.midpoints.tobytes() == full.midpoints.tobytes()
    assert len(inc.cells) == len(full.cells)
    assert all(a.equals_exact(b, 0.0) for a, b in zip(inc.cells, full.cells))
    assert inc.cell_links == full.cell_links
    assert inc.link_cells == full.link_cells
    assert inc.link_edges == full.link_edges


def fresh(scene: Scene) -> FreeSpace:
    """A build from scratch (no cached local scene either)."""
    frame.clear_cache()
    return build_free_space(scene)


def edited(scene: Scene, rng: np.random.Generator) -> Scene | None:
    """A random valid edit of ``scene`` (links dropped, as an edit does), or None."""
    data = scene.to_dict()
    data.pop("links", None)
    obstacles = data["obstacles"]
    xmin, ymin, xmax, ymax = data["bounds"]
    size = max(xmax - xmin, ymax - ymin)
    kind = rng.integers(4) if obstacles else 0
    if kind == 0:  # add a small convex polygon
        c = rng.uniform([xmin, ymin], [xmax, ymax])
        pts = c + rng.uniform(-0.06, 0.06, (5, 2)) * size
        hull = shapely.MultiPoint(pts).convex_hull
        if hull.geom_type != "Polygon":
            return None
        obstacles.append([list(p) for p in hull.exterior.coords[:-1]])
    elif kind == 1:  # move one: small steps, and steps to a neighbour's distance
        i = int(rng.integers(len(obstacles)))
        d = rng.choice([0.005, 0.05, 0.2]) * size * rng.uniform(-1, 1, 2)
        obstacles[i] = [[x + d[0], y + d[1]] for x, y in obstacles[i]]
    elif kind == 2:  # delete one
        del obstacles[int(rng.integers(len(obstacles)))]
    else:  # move one vertex
        i = int(rng.integers(len(obstacles)))
        j = int(rng.integers(len(obstacles[i])))
        d = rng.choice([0.01, 0.1]) * size * rng.uniform(-1, 1, 2)
        obstacles[i][j] = [obstacles[i][j][0] + d[0], obstacles[i][j][1] + d[1]]
    try:
        return scene_from_dict(data, source="edited.json")
    except SceneError:
        return None


def check_chain(scene: Scene, rng: np.random.Generator, edits: int) -> int:
    """Apply ``edits`` random edits, each built on the last; returns how many were valid."""
    data = scene.to_dict()
    data.pop("links", None)
    cur = scene_from_dict(data, source="base.json")
    fs = fresh(cur)
    done = 0
    for _ in range(4 * edits):
        if done == edits:
            break
        new = edited(cur, rng)
        if new is None:
            continue
        try:
            full = fresh(new)
        except SceneError:  # e.g. S or T enclosed: the base build refuses it too
            continue
        frame.clear_cache()
        inc = build_free_space(new, base=fs)
        assert_same(inc, full)
        r_inc = plan_route(inc, new.start, new.target)
        r_full = plan_route(full, new.start, new.target)
        assert r_inc.dijkstra.length == r_full.dijkstra.length
        assert r_inc.link_ids == r_full.link_ids
        cur, fs = new, inc  # the next edit reuses a reused memo
        done += 1
    return done


lean = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@lean
@given(st.integers(0, 2**32 - 1))
def test_edits_of_random_grid_scenes_equal_a_full_rebuild(seed):
    assume(check_chain(random_scene(seed), np.random.default_rng(seed), 3) > 0)


@lean
@given(st.integers(0, 2**32 - 1), st.sampled_from(CLOSED + OPEN))
def test_edits_of_touching_and_near_touching_boxes_equal_a_full_rebuild(seed, gap):
    rng = np.random.default_rng(seed)
    rects = boxes(rng, int(rng.integers(2, 5)), gap * 100.0)
    try:
        scene = make(rects, (0.0, 0.0), (100.0, 100.0))
    except SceneError:
        assume(False)
    assume(check_chain(scene, rng, 3) > 0)


@pytest.mark.parametrize("name", ["forest", "paper", "maze", "touching", "wall-touching"])
def test_edits_of_shipped_scenes_equal_a_full_rebuild(name):
    assert check_chain(load_scene(name), np.random.default_rng(7), 4) == 4


def test_other_bounds_or_hand_drawn_links_build_from_scratch():
    paper = load_scene("paper")  # hand-drawn links: nothing to reuse
    base = build_free_space(paper)
    assert base.memo is None
    data = paper.to_dict()
    data.pop("links")
    auto = scene_from_dict(data)
    assert_same(build_free_space(auto, base=base), fresh(auto))
    data["bounds"] = [0, 0, 210, 210]  # another frame: every answer is asked again
    wider = scene_from_dict(data)
    memo = build_free_space(auto).memo
    assert memo.reuse(frame.local_scene(wider)) is None
    assert_same(build_free_space(wider, base=build_free_space(auto)), fresh(wider))


def test_problem_for_with_a_base_equals_a_fresh_problem():
    data = load_scene("forest").to_dict()
    base = problem_for(scene_from_dict(data))
    data["obstacles"] = data["obstacles"][1:]
    new_scene = scene_from_dict(data)
    inc = problem_for(new_scene, base=base)
    assert inc.scene is new_scene
    assert_same(inc.free_space, fresh(new_scene))
    # The same content again (S and T are a query): the cached problem, whatever the base.
    moved = replace(new_scene, start=(9.0, 9.0))
    assert problem_for(moved, base=base) is inc


def test_route_optima_are_computed_on_first_read_and_kept():
    scene = load_scene("paper")
    fs = build_free_space(scene)
    route = plan_route(fs, scene.start, scene.target)
    assert "corridor" not in vars(route) and "global_opt" not in vars(route)
    assert round(route.dijkstra.length, 4) == 229.0611
    assert round(route.global_opt.length, 4) == 168.3719  # needs the corridor as its bound
    assert route.corridor is route.corridor  # kept, not recomputed
    assert round(route.corridor.length, 4) == 168.3719
    same = plan_route(fs, scene.start, scene.start)  # S == T: zero lengths
    assert same.reachable and same.corridor.length == 0.0 == same.global_opt.length


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_the_corner_angle_rejection_only_rejects_blocked_segments(seed):
    """``Wedges`` drops candidates before the exact test: each one it drops must be one the
    exact test blocks (vertex pairs of random grid scenes, touching L shapes included)."""
    from planner.freespace.links import Obstacles, Wedges, vertices

    loc = frame.local_scene(random_scene(seed))
    verts = vertices(loc.scene)
    assume(len(verts) >= 2)
    a, b = np.triu_indices(len(verts), 1)
    segs = np.stack([verts[a], verts[b]], axis=1)
    wedges = Wedges(loc.scene, verts)
    into = wedges.into(a, segs[:, 1] - segs[:, 0]) | wedges.into(b, segs[:, 0] - segs[:, 1])
    assert into.any()
    clear = Obstacles(loc.scene, loc, verts).clear(segs[into])
    assert not clear.any()


def test_the_editors_edits_rebuild_like_a_fresh_build():
    """The viewer's edit functions (``planner.scene.edit``), merges with overlapped obstacles
    included, chained on forest and maze through ``problem_for(edited, base=...)``."""
    from planner.scene import edit

    for name in ("forest", "maze"):
        scene = load_scene(name)
        problem = problem_for(scene)
        c = scene.obstacles[0].centroid
        corner = np.asarray(scene.obstacles[2].exterior.coords[0]) + 0.8
        square = [[c.x - 3, c.y - 3], [c.x + 3, c.y - 3], [c.x + 3, c.y + 3], [c.x - 3, c.y + 3]]
        steps = [(edit.move_obstacle, (1, 2.0, -1.5)), (edit.move_vertex, (2, 0, corner)),
                 (edit.delete_obstacle, (3,)),
                 (edit.add_obstacle, (square,))]  # over obstacle 0: merged with it
        done = 0
        for fn, args in steps:
            try:
                new = fn(problem.scene, *args)
            except SceneError:
                continue
            inc = problem_for(new, base=problem)
            assert_same(inc.free_space, fresh(new))
            problem = inc
            done += 1
        assert done >= 3
