"""CorridorSearch.run() (each colony straight to the next elimination) is the same search as
stepping it iteration by iteration (what the viewer does)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.colony.corridor_search import CorridorSearch
from planner.colony.params import ColonyParams
from planner.runs.problem import problem_for
from planner.search.corridors import candidate_corridors
from planner.search.route import plan_route


@pytest.mark.parametrize("name,k", [("paper", 1), ("forest", 4), ("maze", 8)])
def test_run_equals_stepping(name: str, k: int) -> None:
    prob = problem_for(name)
    scene = prob.scene
    route = plan_route(prob.free_space, scene.start, scene.target)
    cands = candidate_corridors(prob.free_space, route, k)
    params = ColonyParams(iterations=120, seed=7)
    ran = CorridorSearch(scene.start, scene.target, cands, scene.obstacles, params).run()
    stepper = CorridorSearch(scene.start, scene.target, cands, scene.obstacles, params)
    stepped = stepper.step()
    while not stepper.done:
        stepped = stepper.step()
    assert (ran.alive, ran.leader, ran.best_length, ran.iteration) == (
        stepped.alive, stepped.leader, stepped.best_length, stepped.iteration)
    for a, b in zip(ran.snapshots, stepped.snapshots):
        assert a.iteration == b.iteration
        assert np.array_equal(a.history, b.history)
        assert np.array_equal(a.pheromone, b.pheromone)
        assert np.array_equal(a.tours, b.tours)


def test_run_until_is_stepping() -> None:
    from planner.colony.colony import Colony

    prob = problem_for("paper")
    scene = prob.scene
    route = plan_route(prob.free_space, scene.start, scene.target)
    make = lambda: Colony(scene.start, scene.target, route.portals, scene.obstacles,  # noqa: E731
                          ColonyParams(iterations=90, seed=2))
    a, b = make(), make()
    snap_a = a.run_until(40)
    for _ in range(40):
        snap_b = b.step()
    assert snap_a.iteration == snap_b.iteration == 40
    assert np.array_equal(snap_a.pheromone, snap_b.pheromone)
    assert a.run_until(1000).iteration == 90 and a.run_until(10).iteration == 90
