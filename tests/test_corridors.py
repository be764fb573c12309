"""Corridors beyond Dijkstra's (issue 11): candidates, the shared budget, K = 1, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner.cli.main import main
from planner.colony.colony import Colony, run_colony
from planner.colony.corridor_search import (
    CorridorSearch,
    corridor_seeds,
    pilot_iterations,
    run_corridors,
)
from planner.colony.params import ColonyParams
from planner.freespace.build import build_free_space
from planner.runs.problem import problem_for, scene_names
from planner.scene.validate import scene_from_dict
from planner.search.corridors import candidate_corridors
from planner.search.funnel import corridor_optimum
from planner.search.route import plan_route
from tests.support.heldout_scenes import city_scene, queries, random_scene


def _route(name: str):
    pr = problem_for(name)
    fs = pr.free_space
    return pr, fs, plan_route(fs, pr.scene.start, pr.scene.target)


def _candidates(fs, route, k: int):
    return candidate_corridors(fs, route, k)


def test_candidates_are_distinct_simple_link_sequences_of_the_cell_graph() -> None:
    _, fs, route = _route("forest")
    cands = _candidates(fs, route, 8)
    assert len(cands) == 8
    assert cands[0].link_ids == route.link_ids  # the paper's corridor first
    assert len({c.link_ids for c in cands}) == 8
    adjacent = {frozenset(e) for e in fs.link_edges}
    for c in cands:
        assert len(set(c.link_ids)) == len(c.link_ids)
        assert all(frozenset(p) in adjacent for p in zip(c.link_ids, c.link_ids[1:]))
        assert np.array_equal(c.portals, fs.links[list(c.link_ids)])
        # the estimate is the length of a real path through the corridor (on 5 points per
        # link), so it bounds the corridor's optimum from above
        assert corridor_optimum(route.start, route.target, c.portals).length \
            <= c.estimate + 1e-9


def test_k1_is_the_plain_colony_bit_for_bit() -> None:
    pr, fs, route = _route("paper")
    params = ColonyParams(ants=10, iterations=60, refine=True, seed=7)
    cands = _candidates(fs, route, 1)
    search = CorridorSearch(route.start, route.target, cands, pr.scene.obstacles, params)
    plain = Colony(route.start, route.target, route.portals, pr.scene.obstacles, params)
    while not search.done:
        snap = search.step().snapshots[0]
        ref = plain.step()
        for field in ("lambdas", "lengths", "pheromone", "history", "best_path"):
            assert np.array_equal(getattr(snap, field), getattr(ref, field))
    assert plain.done
    aco, rows = run_corridors(route.start, route.target, cands, pr.scene.obstacles, params)
    ref = run_colony(route.start, route.target, route.portals, pr.scene.obstacles, params)
    for key in ref:
        if key != "elapsed_s":
            assert aco[key] == ref[key], key
    assert len(rows) == 1 and rows[0]["links"] == [k + 1 for k in route.link_ids]


def test_corridor_zero_keeps_the_run_seed_and_the_others_get_children() -> None:
    seeds = corridor_seeds(5, 8)
    assert seeds[0] == 5 and len(set(seeds)) == 8
    assert seeds == corridor_seeds(5, 8)  # deterministic
    assert corridor_seeds(5, 3) == seeds[:3]  # spawn(K)'s children do not depend on K
    assert corridor_seeds(5, 1) == (5,)


def test_budget_is_shared_by_successive_halving() -> None:
    pr, fs, route = _route("paper")
    params = ColonyParams(ants=5, iterations=80, corridors=8)
    cands = _candidates(fs, route, 8)
    search = CorridorSearch(route.start, route.target, cands, pr.scene.obstacles, params)
    final = search.run()
    its = [s.iteration for s in final.snapshots]
    pilot = pilot_iterations(80, 8)
    assert sorted(its) == [pilot] * 4 + [2 * pilot] * 2 + [4 * pilot] + [80]
    assert sum(final.alive) == 1 and final.done
    lengths = [s.best_length for s in final.snapshots]
    assert final.best_length == min(lengths) and final.leader == int(np.argmin(lengths))
    assert sum(its) <= 2 * 80  # about two colonies' worth, not eight


def test_k8_reaches_the_global_optimum_on_forest() -> None:
    """The acceptance figure (K = 8, --refine, 261.38 +- 0.1 %), with a lean colony."""
    pr, fs, route = _route("forest")
    assert route.corridor.length > 1.005 * route.global_opt.length  # the paper's corridor
    params = ColonyParams(ants=10, iterations=200, refine=True, corridors=8)
    aco, rows = run_corridors(route.start, route.target, _candidates(fs, route, 8),
                              pr.scene.obstacles, params)
    assert aco["length"] <= 1.001 * route.global_opt.length
    assert aco["length"] == pytest.approx(261.38, rel=1e-3)
    assert aco["corridor"] != 0


@pytest.mark.parametrize("name", scene_names())
def test_k8_ends_within_0_1_percent_of_the_global_optimum_on_every_shipped_scene(name) -> None:
    pr, fs, route = _route(name)
    params = ColonyParams(ants=10, iterations=80, refine=True, corridors=8)
    aco, rows = run_corridors(route.start, route.target, _candidates(fs, route, 8),
                              fs.scene.obstacles, params)
    assert aco["length"] <= 1.001 * route.global_opt.length
    assert aco["length"] == min(r["colony_length"] for r in rows)


@pytest.mark.parametrize("make,seed", [(random_scene, 0), (city_scene, 1)])
def test_k8_reaches_the_global_optimum_on_held_out_scenes(make, seed) -> None:
    data = make(seed)
    fs = build_free_space(scene_from_dict(data, "heldout.json"))
    # the first query of each is one where the Dijkstra corridor misses the optimum
    s, t = next((s, t) for s, t in queries(data, 8, seed)
                if (r := plan_route(fs, s, t)).corridor.length > 1.001 * r.global_opt.length)
    route = plan_route(fs, s, t)
    cands = _candidates(fs, route, 8)
    params = ColonyParams(ants=10, iterations=100, refine=True, corridors=8)
    aco, _ = run_corridors(route.start, route.target, cands, fs.scene.obstacles, params)
    assert aco["length"] <= 1.001 * route.global_opt.length
    best = min(corridor_optimum(route.start, route.target, c.portals).length for c in cands)
    assert aco["length"] >= best - 1e-9  # a colony never beats its corridors' optima


def test_solve_json_reports_the_corridors(capsys) -> None:
    assert main(["solve", "paper", "--json", "--corridors", "4", "--ants", "5",
                 "--iterations", "40"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["dijkstra"]["length"] == pytest.approx(229.0611, abs=1e-4)
    assert r["optimum"]["global_length"] == pytest.approx(168.3719, abs=1e-4)
    rows = r["corridors"]
    assert [c["rank"] for c in rows] == [0, 1, 2, 3]
    assert rows[0]["links"] == r["dijkstra"]["links"]
    for c in rows:
        assert set(c) >= {"links", "corridor_optimum", "colony_length", "estimate"}
        assert c["colony_length"] >= c["corridor_optimum"] - 1e-9
    assert r["winner"] == r["aco"]["corridor"]
    assert r["aco"]["length"] == min(c["colony_length"] for c in rows)
    best = min(c["corridor_optimum"] for c in rows)
    assert r["optimum"]["best_corridor_length"] == best
    g = r["gaps"]
    assert g["best_corridor_to_global"] == pytest.approx(100 * (best / 168.3719413699133 - 1))
    assert main(["solve", "paper", "--corridors", "4", "--ants", "5",
                 "--iterations", "40"]) == 0
    out = capsys.readouterr().out
    assert "corridors  4 tried, winner #" in out and "best corridor" in out
    assert "of 500 on corridor #" not in out and " on corridor #" in out


def test_solve_corridors_flag_range(capsys) -> None:
    assert main(["solve", "paper", "--corridors", "0"]) == 2
    assert "--corridors" in capsys.readouterr().err
    assert main(["solve", "paper", "--corridors", "17"]) == 2


def test_no_colony_still_lists_the_corridors(capsys) -> None:
    assert main(["solve", "forest", "--json", "--no-colony", "--corridors", "3"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert len(r["corridors"]) == 3 and r["winner"] is None
    assert all(c["colony_length"] is None for c in r["corridors"])


def test_run_steps_k_corridors_and_colony_a_stays_the_dijkstra_corridor() -> None:
    from planner.runs.run import Phase, Run

    pr, fs, route = _route("paper")
    params = ColonyParams(ants=5, iterations=24, corridors=4)
    run = Run(fs, pr.scene.start, pr.scene.target, params, animate=False)
    plain = Run(fs, pr.scene.start, pr.scene.target, params.replace(corridors=1),
                animate=False)
    assert run.state.corridors is None  # before the first iteration
    while not run.finished:
        state = run.advance()
    assert state.phase is Phase.DONE and state.corridors.done
    search = state.corridors
    assert [c.link_ids for c in search.corridors][0] == route.link_ids
    # colony A is corridor 0's colony: the same run as K = 1 up to its elimination
    k0 = search.snapshots[0].iteration
    for _ in range(k0):
        ref = plain.advance().snapshot
    assert np.array_equal(ref.history, state.snapshot.history)
    assert len(run.history) == k0
    # live changes reach every colony; structural ones start a new search
    assert run.set_params(alpha=2.0) is False
    assert all(c.params.alpha == 2.0 for c in run.search.colonies)
    assert run.set_params(corridors=2) is True and len(run.search.corridors) == 2
    assert run.set_params(corridors=1) is True and run.search is None
    assert run.advance().corridors is None


def test_sweep_runs_k_corridors_from_the_parents_candidates() -> None:
    from planner.study.backends import run_task
    from planner.study.engine import load_scenes

    info = load_scenes(["paper"])[0]
    portals = info.corridors_for(3)
    assert len(portals) == 3 and portals[0] == info.route.portals.tolist()
    params = ColonyParams(ants=5, iterations=30, corridors=3)
    base = {k: v for k, v in params.to_dict().items() if k != "seed"}
    task = {"scene": info.data, "hash": info.hash + "-k3", "start": list(info.route.start),
            "target": list(info.route.target), "portals": portals[0], "params": base,
            "runs": [[0, 4]], "corridors": portals}
    got = run_task(task)["results"][0]
    pr, fs, route = _route("paper")
    aco, _ = run_corridors(route.start, route.target, _candidates(fs, route, 3),
                           pr.scene.obstacles, params.replace(seed=4))
    assert got["length"] == aco["length"] and got["history"] == aco["history"]


def test_export_holds_the_corridors_of_a_k_run() -> None:
    from planner.runs.result import result_dict
    from planner.runs.run import Run

    pr, fs, _ = _route("paper")
    run = Run(fs, pr.scene.start, pr.scene.target,
              ColonyParams(ants=5, iterations=8, corridors=3), animate=False)
    while not run.finished:
        run.advance()
    data = json.loads(json.dumps(result_dict(pr.scene, fs.links, run.state, run.start,
                                             run.target)))
    res = data["results"]
    assert [c["rank"] for c in res["corridors"]] == [0, 1, 2]
    assert res["winner"] == run.state.corridors.leader
    win = res["corridors"][res["winner"]]
    assert win["colony_length"] == min(c["colony_length"] for c in res["corridors"])
    assert sum(c["alive"] for c in res["corridors"]) == 1
    assert "corridors" not in result_dict(pr.scene, fs.links, Run(
        fs, pr.scene.start, pr.scene.target, animate=False).state, run.start,
        run.target)["results"]


def test_race_with_k_corridors_keeps_colony_b_on_the_dijkstra_corridor() -> None:
    from planner.runs.run import Phase, Run

    pr, fs, route = _route("paper")
    params = ColonyParams(ants=5, iterations=12, corridors=3)
    run = Run(fs, pr.scene.start, pr.scene.target, params, animate=False)
    run.set_race(params.replace(variant="classic", corridors=1))
    while not run.finished:
        state = run.advance()
    assert state.phase is Phase.DONE and state.corridors.done
    assert state.snapshot_b.iteration == 12
    assert len(state.snapshot_b.best_lambdas) == len(route.link_ids)
