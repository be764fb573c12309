"""The ant colony (planner/colony/colony.py): determinism, paths, update formulas, the paper's
table."""

from __future__ import annotations

import json
from functools import cache

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from planner.colony.colony import Colony, run_colony
from planner.colony.graph import PAPER_GRID, grid_lambdas
from planner.colony.params import ColonyParams
from planner.colony.snapshot import ColonySnapshot
from planner.geometry import path_length

# The paper route (paper-scene.md): links 8, 7, 6, 12, 13, 11 with their published ends A -> B.
S = np.array([20.0, 180.0])
T = np.array([160.0, 90.0])
PORTALS = np.array(
    [
        [(60, 160), (60, 200)],
        [(120, 160), (60, 160)],
        [(100, 140), (120, 160)],
        [(80, 80), (140, 100)],
        [(140, 100), (100, 40)],
        [(140, 100), (140, 80)],
    ],
    dtype=float,
)
OBSTACLES = [
    Polygon(v)
    for v in (
        [(40, 140), (60, 160), (100, 140), (60, 120)],
        [(50, 30), (30, 40), (80, 80), (100, 40)],
        [(120, 160), (140, 100), (180, 170), (165, 180)],
        [(120, 40), (170, 40), (140, 80)],
    )
]
DIJKSTRA = 229.0611
CORRIDOR = 168.3719413699133  # corridor optimum of the paper route (lambdas 0,1,0,1,0,0)
PAPER_BEST = 173.8837
PAPER_ITERATION = 98


def grid_optimum(start, target, portals, grid: np.ndarray) -> float:
    """Exact best grid path (dynamic programming over the layers): a test-only reference."""
    pts = [np.asarray(start, float)[None]]
    pts += [p[0] + (p[1] - p[0]) * grid[:, None] for p in portals]
    pts += [np.asarray(target, float)[None]]
    cost = np.zeros(1)
    for a, b in zip(pts[:-1], pts[1:]):
        d = np.sqrt(((a[:, None] - b[None]) ** 2).sum(-1))
        cost = (cost[:, None] + d).min(axis=0)
    return float(cost[0])


def midpoint_length(start, target, portals) -> float:
    return path_length(np.vstack([start, portals.mean(axis=1), target]))


def collision_free(path: np.ndarray, obstacles) -> bool:
    """No segment enters an obstacle's interior (boundary contact allowed, 1e-7 tolerance)."""
    shrunk = [o.buffer(-1e-7) for o in obstacles]
    segs = [LineString(path[i : i + 2]) for i in range(len(path) - 1) if
            not np.array_equal(path[i], path[i + 1])]
    return not any(s.intersects(o) for s in segs for o in shrunk if not o.is_empty)


def check_path(snap: ColonySnapshot, start, target, portals, obstacles) -> None:
    path = snap.best_path
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], target)
    assert snap.best_length == path_length(path)
    a, b = portals[:, 0], portals[:, 1]
    np.testing.assert_allclose(path[1:-1], a + (b - a) * snap.best_lambdas[:, None], atol=1e-9)
    assert np.all((snap.best_lambdas >= 0) & (snap.best_lambdas <= 1))
    assert collision_free(path, obstacles)


PAPER_DYNAMICS = {"restart": "off", "mmas": "off", "local_search": "off"}
"""The improved variant with nothing of ours: the paper's formulas 8-15 alone."""


def small(**kw) -> ColonyParams:
    return ColonyParams(**{"ants": 12, "iterations": 30, **kw})


# ---------------------------------------------------------------- determinism and API


@pytest.mark.parametrize("variant", ["classic", "improved"])
def test_same_seed_same_run_bit_for_bit(variant: str) -> None:
    p = ColonyParams(variant=variant, iterations=60, seed=5, refine=True)
    a = Colony(S, T, PORTALS, OBSTACLES, p)
    b = Colony(S, T, PORTALS, OBSTACLES, p)
    for _ in range(60):
        sa, sb = a.step(), b.step()
        for field in ("lambdas", "lengths", "pheromone", "grid_values", "best_path", "history"):
            assert np.array_equal(getattr(sa, field), getattr(sb, field)), field
    assert sa.done and sb.done


def test_different_seeds_differ() -> None:
    a = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(seed=1)).step()
    b = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(seed=2)).step()
    assert not np.array_equal(a.lambdas, b.lambdas)
    assert not np.array_equal(a.lengths, b.lengths)


def test_snapshot_shapes_and_read_only() -> None:
    p = small()
    c = Colony(S, T, PORTALS, OBSTACLES, p)
    assert c.snapshot is None and not c.done
    s = c.step()
    n, m, G = 6, p.ants, 11
    assert s.iteration == 1 and c.snapshot is s
    assert s.lambdas.shape == (m, n) and s.tours.shape == (m, n + 2, 2)
    assert s.lengths.shape == (m,) and s.pheromone.shape == (n + 1, G, G)
    assert s.grid_values.shape == (n, G) and s.best_path.shape == (n + 2, 2)
    assert s.history.shape == (1,) and s.iter_best_history.shape == (1,)
    assert s.lengths[s.iter_best] == s.lengths.min() and s.lengths[s.iter_worst] == s.lengths.max()
    for k in range(m):  # every tour's length is the length of its points
        assert s.lengths[k] == pytest.approx(path_length(s.tours[k]), rel=1e-12)
    for arr in (s.lambdas, s.tours, s.lengths, s.pheromone, s.grid_values, s.best_path,
                s.best_lambdas, s.history, s.iter_best_history):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[...] = 0
    final = c.run()
    assert final.done and final.iteration == p.iterations and c.done
    assert c.step() is final  # stepping a finished colony is a no-op
    assert np.all(np.diff(final.history) <= 0)
    assert final.history[-1] == final.best_length
    assert final.history[final.best_iteration - 1] == final.best_length
    assert final.best_iteration == 1 or final.history[final.best_iteration - 2] > final.best_length


def test_q0_schedule() -> None:
    p = small(delta=0.8, iterations=10)
    c = Colony(S, T, PORTALS, OBSTACLES, p)
    q0 = [c.step().q0 for _ in range(10)]
    assert q0 == pytest.approx([0.8 * (10 - it) / 10 for it in range(1, 11)])
    c = Colony(S, T, PORTALS, OBSTACLES, small(variant="classic"))
    assert c.step().q0 == 0.0


def test_set_params_live_and_structural() -> None:
    c = Colony(S, T, PORTALS, OBSTACLES, small())
    c.step()
    c.step()
    assert c.set_params(alpha=2.0, beta=1.0, rho=0.3, q=5.0, tau0=2.0, local_rate=0.5,
                        delta=0.7, mu0=1.5, epsilon=0.5, global_update="floor") is False
    assert c.params.alpha == 2.0 and c.snapshot.iteration == 2
    assert c.step().iteration == 3
    with pytest.raises(ValueError, match="rho"):
        c.set_params(rho=2.0)
    assert c.params.rho == 0.3
    for change in ({"ants": 7}, {"grid": "paper"}, {"seed": 9}, {"variant": "classic"},
                   {"refine": True}, {"iterations": 40}):
        assert c.set_params(**change) is True
        assert c.snapshot is None
        s = c.step()
        assert s.iteration == 1
    assert s.lambdas.shape == (7, 6) and s.grid_values.shape == (6, 10)


def test_zero_links_goes_straight() -> None:
    s = Colony(S, T, np.zeros((0, 2, 2)), OBSTACLES, small()).run()
    assert s.best_path.shape == (2, 2) and s.best_lambdas.shape == (0,)
    assert s.best_length == pytest.approx(float(np.hypot(*(T - S))))
    out = run_colony(S, T, [], [], small(variant="classic"))
    assert out["path"] == [S.tolist(), T.tolist()] and out["lambdas"] == []


def test_run_colony_json_object() -> None:
    out = run_colony(S, T, PORTALS, OBSTACLES, small(grid="paper", seed=4))
    assert set(out) == {"variant", "grid", "length", "path", "lambdas", "history",
                        "best_iteration", "iterations", "seed", "elapsed_s", "restarts",
                        "stagnation_history", "kernel"}
    assert out["kernel"] in ("c", "numpy")
    json.dumps(out)
    assert out["variant"] == "improved" and out["grid"] == "paper" and out["seed"] == 4
    assert out["iterations"] == 30 and len(out["history"]) == 30
    assert out["length"] == out["history"][-1] == path_length(np.array(out["path"]))
    assert len(out["lambdas"]) == 6 and out["elapsed_s"] > 0


def test_grids() -> None:
    assert np.array_equal(grid_lambdas(11), np.linspace(0, 1, 11))
    assert np.allclose(grid_lambdas("paper"), np.arange(1, 11) / 10) and len(PAPER_GRID) == 10
    s = Colony(S, T, PORTALS, OBSTACLES, small(grid="paper")).step()
    assert np.allclose(s.grid_values, np.tile(PAPER_GRID, (6, 1)))
    assert set(np.unique(s.lambdas)) <= set(PAPER_GRID)


# ---------------------------------------------------------------- update formulas


def _edges(snap: ColonySnapshot, G: int) -> np.ndarray:
    """Flat pheromone ids (n+1, m) of every ant's edges, from the snapshot's lambdas."""
    n = snap.lambdas.shape[1]
    grid = snap.grid_values
    idx = np.zeros((snap.lambdas.shape[0], n + 2), dtype=int)
    for k in range(n):
        idx[:, k + 1] = np.abs(grid[k][None, :] - snap.lambdas[:, k][:, None]).argmin(axis=1)
    return (np.arange(n + 1)[:, None] * G * G + idx[:, :-1].T * G + idx[:, 1:].T)


def test_lockstep_local_update() -> None:
    """rho = 0 and Q = 0 isolate formula 14: tau <- (1-lam)^c tau + (1 - (1-lam)^c) tau0."""
    c = Colony(S, T, PORTALS, OBSTACLES, small(rho=0.0, q=0.0, local_rate=0.3, **PAPER_DYNAMICS))
    before = np.array(c.step().pheromone)
    c.set_params(tau0=4.0)
    s = c.step()
    cnt = np.bincount(_edges(s, 11).ravel(), minlength=before.size).reshape(before.shape)
    keep = 0.7**cnt
    np.testing.assert_allclose(s.pheromone, keep * before + (1 - keep) * 4.0, rtol=1e-12)
    assert cnt.sum() == 12 * 7 and (cnt > 1).any()  # several ants share edges


@pytest.mark.parametrize("mode", ["paper", "floor", "classic"])
def test_improved_global_update(mode: str) -> None:
    """local_rate = 0 isolates formula 15 on the iteration-best tour."""
    p = small(local_rate=0.0, rho=0.4, q=50.0, global_update=mode, global_floor=0.05,
              **PAPER_DYNAMICS)
    c = Colony(S, T, PORTALS, OBSTACLES, p)
    before = np.array(c.step().pheromone)
    for _ in range(5):
        s = c.step()
        lg, lb, lG = s.lengths.min(), s.lengths.max(), s.best_length
        factor = (lg - lG) / lG
        if mode == "floor":
            factor = max(factor, 0.05)
        deposit = 50.0 / lg * factor * (lg + lb) / 2
        if mode == "classic" and lg == lG:
            deposit = 50.0 / lg
        expect = 0.6 * before
        expect.reshape(-1)[_edges(s, 11)[:, s.iter_best]] += 0.4 * deposit
        np.testing.assert_allclose(s.pheromone, np.maximum(expect, 1.5e-9), rtol=1e-12)
        before = np.array(s.pheromone)


def test_classic_global_update() -> None:
    p = small(variant="classic", rho=0.25, q=30.0)
    c = Colony(S, T, PORTALS, OBSTACLES, p)
    before = np.array(c.step().pheromone)
    s = c.step()
    dep = np.zeros(before.size)
    E = _edges(s, 11)
    for k in range(p.ants):
        np.add.at(dep, E[:, k], 30.0 / s.lengths[k])
    np.testing.assert_allclose(s.pheromone.reshape(-1), 0.75 * before.reshape(-1) + 0.25 * dep,
                               rtol=1e-12)


def test_greedy_rule_takes_argmax() -> None:
    """delta = 1 at iteration 1 of a long run: q0 ~ 1, so almost every choice is the argmax."""
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(delta=1.0, iterations=100000, ants=50))
    s = c.step()
    # all ants start at S with uniform pheromone: the greedy first choice is one point
    counts = np.unique(s.lambdas[:, 0], return_counts=True)[1]
    assert counts.max() >= 49


# ---------------------------------------------------------------- paths and quality


@pytest.mark.parametrize("grid", [11, "paper", 5, 21])
@pytest.mark.parametrize("variant", ["classic", "improved"])
def test_paths_valid_and_never_worse_than_dijkstra(variant: str, grid) -> None:
    for seed in range(3):
        s = Colony(S, T, PORTALS, OBSTACLES,
                   ColonyParams(variant=variant, grid=grid, seed=seed, iterations=100)).run()
        check_path(s, S, T, PORTALS, OBSTACLES)
        assert s.best_length >= CORRIDOR - 1e-9
        assert s.best_length >= grid_optimum(S, T, PORTALS, grid_lambdas(grid)) - 1e-9
        if grid != "paper" and grid % 2 == 1:  # the grid holds 0.5
            assert s.best_length <= midpoint_length(S, T, PORTALS)


def test_refine_reaches_interior_optimum() -> None:
    """A bent corridor whose optimum is not on any grid: refine gets within 0.1 %."""
    portals = np.array([[(10, -10), (10, 7)], [(20, 3), (20, 30)], [(30, -5), (30, 12.3)],
                        [(40, 17), (40, 1.7)], [(50, -3), (50, 40)]], dtype=float)
    s0, t0 = np.array([0.0, 0.0]), np.array([60.0, 25.0])
    from planner.search.funnel import corridor_optimum

    best = corridor_optimum(s0, t0, portals).length
    fine = grid_optimum(s0, t0, portals, np.linspace(0, 1, 2001))
    assert best == pytest.approx(fine, rel=1e-6)
    coarse = [run_colony(s0, t0, portals, [], ColonyParams(seed=k))["length"] for k in range(5)]
    refined = [run_colony(s0, t0, portals, [], ColonyParams(seed=k, refine=True))["length"]
               for k in range(5)]
    assert np.median(refined) <= best * 1.001
    assert np.median(refined) < np.median(coarse)
    assert min(refined) >= best - 1e-9


def test_paper_table() -> None:
    """Table I on the paper route, 30 seeds (the paper reports 173.8837 m at iteration 98)."""
    assert midpoint_length(S, T, PORTALS) == pytest.approx(DIJKSTRA, abs=1e-4)
    paper = [run_colony(S, T, PORTALS, OBSTACLES, ColonyParams(grid="paper", seed=k))
             for k in range(30)]
    assert np.median([r["length"] for r in paper]) <= PAPER_BEST
    assert np.median([r["best_iteration"] for r in paper]) <= PAPER_ITERATION
    default = [run_colony(S, T, PORTALS, OBSTACLES, ColonyParams(seed=k))["length"]
               for k in range(30)]
    assert np.median(default) <= CORRIDOR * (1 + 1e-4)


# ---------------------------------------------------------------- shipped scenes


@cache
def _scene_route(name: str):
    from planner.formats.load import load_scene
    from planner.freespace.build import build_free_space
    from planner.search.route import plan_route

    scene = load_scene(name)
    route = plan_route(build_free_space(scene), scene.start, scene.target)
    return scene, route


def _scene_names() -> list[str]:
    try:
        from planner.formats.load import list_scenes
    except ImportError:  # pragma: no cover - planner core not there yet
        return []
    return [p.stem if hasattr(p, "stem") else str(p) for p in list_scenes()]


@pytest.mark.parametrize("name", _scene_names())
def test_never_longer_than_dijkstra_on_every_shipped_scene(name: str) -> None:
    """Without refine and with a short budget too: the grid holds 0.5, the bound holds."""
    scene, route = _scene_route(name)
    if not route.dijkstra.reachable:
        pytest.skip("no route")
    portals = np.asarray(route.portals, dtype=float)
    mid = midpoint_length(np.asarray(scene.start, float), np.asarray(scene.target, float),
                          portals)
    assert mid == pytest.approx(route.dijkstra.length, rel=1e-9)
    for variant in ("classic", "improved"):
        for seed in range(3):
            out = run_colony(scene.start, scene.target, portals, scene.obstacles,
                             ColonyParams(variant=variant, seed=seed, iterations=20))
            assert out["length"] <= mid


@pytest.mark.parametrize("name", _scene_names())
def test_refine_on_every_shipped_scene(name: str) -> None:
    """Improved colony with --refine: median of 10 seeds within 0.1 % of the corridor optimum."""
    scene, route = _scene_route(name)
    if route.corridor is None or not route.dijkstra.reachable:
        pytest.skip("no route")
    portals = np.asarray(route.portals, dtype=float)
    lengths = []
    for seed in range(10):
        s = Colony(scene.start, scene.target, portals, scene.obstacles,
                   ColonyParams(refine=True, seed=seed)).run()
        check_path(s, np.asarray(scene.start, float), np.asarray(scene.target, float), portals,
                   scene.obstacles)
        assert s.best_length <= route.dijkstra.length + 1e-9
        if route.global_opt is not None:
            assert s.best_length >= route.global_opt.length - 1e-6
        assert s.history[-1] == s.best_length
        lengths.append(s.best_length)
    assert np.median(lengths) <= route.corridor.length * 1.001


def test_obstacle_distances_vectorised() -> None:
    """d(j, b) is 0 at obstacle vertices and matches shapely point by point elsewhere."""
    c = Colony(S, T, PORTALS, OBSTACLES, small())
    union = shapely.union_all(OBSTACLES)
    pts = PORTALS[:, 0][:, None] + (PORTALS[:, 1] - PORTALS[:, 0])[:, None] * np.linspace(
        0, 1, 11)[None, :, None]
    expect = [[union.distance(shapely.Point(*p)) for p in row] for row in pts]
    dob = c.state.layers.obstacle_distance
    np.testing.assert_allclose(dob, expect, atol=1e-12)
    assert dob[0, 0] == 0.0
