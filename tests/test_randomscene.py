"""Random scenes: valid, seeded, clear of each other, with a path from S to T."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from planner.cli.main import main
from planner.formats.load import load_scene
from planner.runs.problem import problem_for
from planner.scene.errors import SceneError
from planner.scene.random import random_scene
from planner.scene.validate import scene_from_dict
from planner.search.route import plan_route


@pytest.mark.parametrize("n, seed", [(0, 0), (1, 5), (8, 1), (30, 2), (150, 3)])
def test_random_scene_is_valid_clear_and_has_a_path(n, seed):
    scene = random_scene(n, seed)
    assert len(scene.obstacles) == n
    again = scene_from_dict(scene.to_dict())  # the loader accepts it as a file
    assert again.obstacles == scene.obstacles
    gap = min(0.02 * 200, 0.6 * np.sqrt(0.25 * 200 * 200 / (max(n, 1) * np.pi * 0.6)))
    obs = np.array(scene.obstacles, dtype=object)
    if n >= 2:
        left, right = shapely.STRtree(obs).query(obs, predicate="dwithin", distance=gap)
        assert (left == right).all()  # every pair at least the clearance apart
    for o in scene.obstacles:
        assert o.is_valid and o.convex_hull.equals(o)
        xmin, ymin, xmax, ymax = o.bounds
        assert min(xmin, ymin, 200 - xmax, 200 - ymax) >= gap
    for p in (scene.start, scene.target):
        if n:
            assert shapely.distance(obs, shapely.Point(p)).min() >= gap
    route = plan_route(problem_for(scene).free_space, scene.start, scene.target)
    assert route.reachable
    assert np.hypot(*np.subtract(scene.start, scene.target)) >= 100 or n >= 30


def test_same_seed_same_scene_other_seed_other_scene():
    a, b, c = random_scene(12, 42), random_scene(12, 42), random_scene(12, 43)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != c.to_dict()
    assert random_scene(3, 1, bounds=(10, 10, 60, 40)).bounds == (10, 10, 60, 40)


@pytest.mark.parametrize("kwargs, words", [
    ({"n": -1, "seed": 0}, "number of obstacles"), ({"n": 10**6, "seed": 0}, "0..10000"),
    ({"n": 2.5, "seed": 0}, "integer"), ({"n": 2, "seed": -3}, "seed"),
    ({"n": 2, "seed": 0, "clearance": 0}, "clearance"),
    ({"n": 2000, "seed": 0, "clearance": 20}, "could not place"),
])
def test_bad_random_arguments_are_one_line(kwargs, words):
    with pytest.raises(SceneError, match=words):
        random_scene(**kwargs)


def test_scenes_new_prints_or_writes_the_scene(tmp_path, capsys):
    assert main(["scenes", "new", "--random", "6", "--seed", "9"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == random_scene(6, 9).to_dict()
    out = tmp_path / "r.geojson"
    assert main(["scenes", "new", "--random", "6", "--seed", "9", "--out", str(out)]) == 0
    assert load_scene(out).to_dict() == printed
    assert main(["solve", str(out), "--no-colony"]) == 0
    capsys.readouterr()
    for argv, words in ((["scenes", "new"], "--random N"),
                        (["scenes", "new", "--random", "-2"], "number of obstacles"),
                        (["scenes", "--random", "3"], "belongs to 'antlink scenes new'"),
                        (["scenes", "new", "--random", "3", "--out", str(tmp_path / "x.pgm")],
                         "cannot tell the output format")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1, err
