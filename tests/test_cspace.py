"""Robot radius: the configuration space keeps every planned path R clear of the real scene."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.cli.main import main
from planner.colony.colony import run_colony
from planner.colony.params import ColonyParams
from planner.formats.load import list_scenes, load_scene
from planner.runs.problem import problem_for
from planner.scene.cspace import clearance, configuration_scene, inflated_outlines
from planner.scene.errors import SceneError
from planner.scene.inflate import GROWTH
from planner.scene.random import random_scene
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route
from tests.support.helpers import make_scene, paper_dict

SCENES = [p.stem for p in list_scenes()]
SLACK = 1e-9


def _radii(scene) -> tuple[float, float]:
    """A small and a large radius that S and T allow (a mitred corner reaches up to 2 R)."""
    room = min(clearance(scene, [scene.start]), clearance(scene, [scene.target]))
    return min(1.0, 0.15 * room), 0.45 * room


def _check_paths(name, scene, radii):
    """Plan with each radius; every path keeps it from the real obstacles and walls."""
    reached = []
    for r in radii:
        sr = scene.with_radius(r)
        problem = problem_for(sr)
        assert problem.scene is sr  # the user's scene; the free space is the inflated one
        cs = problem.free_space.scene
        assert cs is configuration_scene(sr) and cs.radius == 0 and cs.links is None
        route = plan_route(problem.free_space, sr.start, sr.target)
        reached.append(route.reachable)
        if not route.reachable:
            continue
        colony = run_colony(route.start, route.target, route.portals, cs.obstacles,
                            ColonyParams(ants=8, iterations=20, seed=3))
        for what, path in (("dijkstra", route.dijkstra.path),
                           ("corridor", route.corridor.path),
                           ("global", route.global_opt.path),
                           ("colony", np.array(colony["path"]))):
            assert clearance(scene, path) >= r - SLACK, (name, r, what)
            # and a point robot in the configuration space never enters a grown obstacle
            line = shapely.LineString(path)
            for o in cs.obstacles:
                assert not line.relate_pattern(o.buffer(-1e-7), "T********"), (name, r, what)
    return reached


@pytest.mark.parametrize("name", SCENES)
def test_every_path_keeps_the_radius(name):
    scene = load_scene(name)
    reached = _check_paths(name, scene, _radii(scene))
    assert reached[0], f"{name}: no path for the small radius {_radii(scene)[0]}"


@settings(max_examples=12, deadline=None)
@given(n=st.integers(0, 25), seed=st.integers(0, 2**32 - 1), share=st.floats(0.05, 0.45))
def test_random_scenes_keep_the_radius(n, seed, share):
    scene = random_scene(n, seed)
    room = min(clearance(scene, [scene.start]), clearance(scene, [scene.target]))
    gap = min(0.02 * 200, 0.6 * (0.25 * 200 * 200 / (max(n, 1) * 3.14159 * 0.6)) ** 0.5)
    # grown corners reach up to 2 R (mitre limit 2): with 4 R below the random scene's
    # clearance every gap stays open, so a path must exist
    r = min(share * room, 0.24 * gap)
    assert _check_paths(f"random-{n}-{seed}", scene, [r]) == [True]


def test_radius_zero_is_the_same_scene_and_the_paper_numbers():
    scene = load_scene("paper")
    assert configuration_scene(scene) is scene
    assert inflated_outlines(scene) == ()
    assert "radius" not in scene.to_dict()
    problem = problem_for(scene.with_radius(0.0))
    route = plan_route(problem.free_space, scene.start, scene.target)
    assert route.dijkstra.length == pytest.approx(229.0611, abs=5e-5)
    assert route.global_opt.length == pytest.approx(168.3719, abs=5e-5)


def test_solve_radius_zero_is_bit_identical(capsys):
    assert main(["solve", "paper", "--json", "--no-colony"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(["solve", "paper", "--json", "--no-colony", "--radius", "0"]) == 0
    zero = json.loads(capsys.readouterr().out)
    assert zero == plain
    assert plain["dijkstra"]["length"] == 229.06114355209758
    assert plain["optimum"]["global_length"] == 168.3719413699133


def test_solve_radius_flag_overrides_the_file(tmp_path, capsys):
    data = paper_dict()
    data["radius"] = 30.0  # S is 20 from the left wall: refused ...
    path = tmp_path / "big.json"
    path.write_text(json.dumps(data))
    assert main(["solve", str(path), "--no-colony"]) == 2
    err = capsys.readouterr().err
    assert "start S (20, 180) is 20 from the left wall" in err and "radius 30" in err
    # ... unless the flag says otherwise
    assert main(["solve", str(path), "--no-colony", "--json", "--radius", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["radius"] == 3.0 and out["automatic_links"]
    scene = load_scene("paper")
    assert clearance(scene, out["optimum"]["global_path"]) >= 3.0 - SLACK


def test_radius_round_trips_through_the_file_format():
    scene = load_scene("paper").with_radius(2.5)
    data = scene.to_dict()
    assert data["radius"] == 2.5
    again = scene_from_dict(data)
    assert again.radius == 2.5 and again.obstacles == scene.obstacles


@pytest.mark.parametrize("value, words", [
    (-1, "must be >= 0, got -1"), (float("nan"), "finite"), (float("inf"), "finite"),
    (True, "must be a number"), ("3", "must be a number"), (100, "too large for the field"),
    (1e300, "too large"),
])
def test_bad_radius_is_one_line(value, words):
    with pytest.raises(SceneError) as info:
        load_scene("paper").with_radius(value)
    assert words in str(info.value) and "\n" not in str(info.value)
    data = paper_dict()
    data["radius"] = value
    with pytest.raises(SceneError, match="radius"):
        scene_from_dict(data, source="x.json")


def test_start_and_target_inside_the_inflated_space_are_refused():
    scene = load_scene("paper").with_radius(5)
    with pytest.raises(SceneError, match=r"start S \(38, 140\) is 2 from obstacle 1, closer "
                                         r"than the robot radius 5"):
        scene.with_endpoints((38, 140), scene.target)
    with pytest.raises(SceneError, match=r"target T \(197, 90\) is 3 from the right wall"):
        scene.with_endpoints(scene.start, (197, 90))
    # beyond R from the corner (40, 140) but inside its grown outline (whose rounded corner is
    # a polygon around the arc, at most GROWTH R out)
    grown = configuration_scene(scene).obstacles
    near = [(40 + d * np.cos(a), 140 + d * np.sin(a))
            for a in np.linspace(0.75 * np.pi, 1.25 * np.pi, 91) for d in (5.05, 5.2, 5.35)]
    inside = [p for p in near if any(o.contains(shapely.Point(p)) for o in grown)]
    assert inside and all(5.0 < np.hypot(p[0] - 40, p[1] - 140) < GROWTH * 5 for p in inside)
    with pytest.raises(SceneError, match=r"from obstacle 1, inside its outline grown by the "
                                         r"robot radius 5 \(grown by 5.41196 so that"):
        scene.with_endpoints(inside[0], scene.target)
    # below obstacle 4's bottom edge: on the grown outline (GROWTH R out) is allowed, R out
    # (inside the 8 % the outline adds) is refused
    on = (145.0, 40.0 - GROWTH * 5)
    assert scene.with_endpoints(scene.start, on).target == on
    with pytest.raises(SceneError, match=r"target T \(145, 35\) is 5 from obstacle 4, inside "
                                         r"its outline grown by the robot radius 5"):
        scene.with_endpoints(scene.start, (145, 35))
    # the free space's own scene (the configuration scene) speaks of the radius too
    fs = problem_for(scene).free_space
    with pytest.raises(SceneError, match="robot radius 5"):
        plan_route(fs, (38, 140), scene.target)


def test_ring_closed_by_grown_obstacles_keeps_its_inside_free():
    # four bars around the centre with gaps of 1: a radius 1 closes the gaps into one ring,
    # whose hole is cut into pieces (scenes have no holes) so the inside stays free space
    bars = [[[3, 3], [7, 3], [7, 3.5], [3, 3.5]], [[7.5, 3], [8, 3], [8, 7], [7.5, 7]],
            [[3, 7.5], [7, 7.5], [7, 8], [3, 8]], [[2, 4], [2.5, 4], [2.5, 7], [2, 7]]]
    scene = make_scene(bars, start=(5, 5.5), target=(9, 9), bounds=(0, 0, 12, 12))
    assert plan_route(problem_for(scene).free_space, scene.start, scene.target).reachable
    grown = scene.with_radius(1.0)
    cs = configuration_scene(grown)
    assert len(cs.obstacles) >= 2 and all(not o.interiors for o in cs.obstacles)
    assert shapely.union_all(cs.obstacles).interiors  # together they enclose S
    assert not plan_route(problem_for(grown).free_space, grown.start, grown.target).reachable
    inside = grown.with_endpoints((5, 5.5), (4.5, 5))  # both inside the ring: a path
    route = plan_route(problem_for(inside).free_space, inside.start, inside.target)
    assert route.reachable and clearance(scene, route.global_opt.path) >= 1.0 - SLACK


@pytest.mark.parametrize("r", [1.0, 2 * 2 ** 0.5 / 2 / GROWTH, 1.2])
def test_grown_obstacles_meeting_near_a_corner_are_valid(r):
    # diagonal squares whose grown corners pass, (nearly) touch, or overlap
    squares = [[[1, 1], [3, 1], [3, 3], [1, 3]], [[5, 5], [7, 5], [7, 7], [5, 7]]]
    scene = make_scene(squares, start=(8.5, 1.5), target=(1.5, 8.5)).with_radius(r)
    cs = configuration_scene(scene)
    assert len(cs.obstacles) in (1, 2) and cs.bounds == (r, r, 10 - r, 10 - r)
    route = plan_route(problem_for(scene).free_space, scene.start, scene.target)
    assert route.reachable
    assert clearance(scene, route.global_opt.path) >= r - SLACK


def test_overlapping_grown_obstacles_merge_and_clip_to_the_moved_in_walls():
    scene = load_scene("forest").with_radius(3.0)
    outlines = inflated_outlines(scene)
    assert 0 < len(outlines) < len(scene.obstacles)
    inner = shapely.box(*configuration_scene(scene).bounds)
    for o in outlines:
        assert inner.covers(o) and o.is_valid and not o.interiors
    # every real obstacle lies inside the union of the outlines, R deep (a round buffer is the
    # exact disc inflation up to its chords, which lie inside it)
    grown = shapely.union_all(outlines)
    for o in scene.obstacles:
        assert grown.covers(o.buffer(3.0 - 1e-6).intersection(inner))
