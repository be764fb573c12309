"""The colony's search: stagnation measure, restarts, transition terms, live parameters."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.colony.colony import Colony
from planner.colony.graph import edge_ids, grid_lambdas, layer_distances, layer_points
from planner.colony.local_search import (
    descend,
    descend_lists,
    distance_lists,
    local_search,
    segment_shift,
    segment_shift_lists,
)
from planner.colony.params import ColonyParams
from planner.colony.stagnation import tour_stagnation
from tests.test_aco import OBSTACLES, PORTALS, S, T


def test_tour_stagnation_extremes() -> None:
    same = np.zeros((8, 3), dtype=int)
    assert tour_stagnation(same, 5) == 1.0
    # 10 ants on a 5-point grid: 2 ants per point on every link and 10 distinct edges
    # between consecutive links: as spread as 10 ants can be
    a = np.arange(10)
    p1 = a % 5
    p2 = (p1 + a // 5) % 5
    p3 = (p2 + a // 5) % 5
    spread = np.stack([p1, p2, p3], axis=1)
    assert tour_stagnation(spread, 5) == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < tour_stagnation(np.stack([p1, p1, p1], axis=1), 5) < 1.0
    assert tour_stagnation(np.zeros((1, 3), dtype=int), 5) == 1.0  # one ant: one tour
    half = np.array([[0], [0], [1], [1]])
    assert 0.0 < tour_stagnation(half, 4) < 1.0


def test_snapshot_stagnation_matches_the_ants_points() -> None:
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(grid="paper", ants=10, iterations=40))
    for _ in range(40):
        snap = c.step()
        idx = np.rint(snap.lambdas * 10).astype(int) - 1  # paper grid: 0.1 .. 1.0
        assert snap.stagnation == pytest.approx(tour_stagnation(idx, 10), abs=1e-12)
    assert snap.stagnation_history.shape == (40,)
    assert snap.stagnation_history[-1] == snap.stagnation
    assert not snap.stagnation_history.flags.writeable


@pytest.mark.parametrize("variant", ["classic", "improved"])
def test_transition_terms(variant: str) -> None:
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(variant=variant, iterations=20))
    for _ in range(3):
        c.step()
    for layer, point in ((0, 0), (3, 4), (5, 10)):
        t = c.transition_terms(layer, point)
        assert set(t) == {"tau_alpha", "eta_beta", "gamma_epsilon", "probability", "q0"}
        w = t["tau_alpha"] * t["eta_beta"] * t["gamma_epsilon"]
        np.testing.assert_allclose(t["probability"], w / w.sum(), rtol=1e-12)
        assert t["probability"].shape == (11,)
    expect_q0 = 0.5 * (20 - 4) / 20 if variant == "improved" else 0.0
    assert c.transition_terms(1, 1)["q0"] == pytest.approx(expect_q0)
    if variant == "classic":
        assert np.all(c.transition_terms(1, 1)["gamma_epsilon"] == 1.0)
    for bad in ((-1, 0), (6, 0), (0, 1), (2, 11)):
        with pytest.raises(ValueError):
            c.transition_terms(*bad)


def test_restart_on_stagnation_and_off_switch() -> None:
    p = ColonyParams(grid="paper", ants=10, seed=3, mmas="off", local_search="off")
    on = Colony(S, T, PORTALS, OBSTACLES, p)
    flags = [on.step().restarted for _ in range(p.iterations)]
    snap = on.snapshot
    assert snap.restarts == sum(flags) > 0
    off = Colony(S, T, PORTALS, OBSTACLES, p.replace(restart="off")).run()
    assert off.restarts == 0 and not off.restarted


def _stagnated(params: ColonyParams, repeat: int = 10) -> Colony:
    """A colony stepped until its iteration best has repeated ``repeat`` times in a row."""
    c = Colony(S, T, PORTALS, OBSTACLES, params)
    run = 0
    last = None
    while run < repeat:
        snap = c.step()
        ib = float(snap.lengths[snap.iter_best])
        run = run + 1 if ib == last else 0
        last = ib
        assert not snap.done, "the colony never repeated itself"
    return c


@pytest.mark.parametrize("seed", range(5))
def test_live_beta_change_acts_within_five_iterations(seed: int) -> None:
    """The issue's demonstration: a paper run (paper grid, Table I) at iteration 64, where the
    paper's dynamics had long stagnated; beta -> 0 changes the iteration-best lengths within
    5 iterations."""
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(grid="paper", seed=seed))
    for _ in range(64):
        c.step()
    stuck = float(c.snapshot.iter_best_history[-1])
    c.set_params(beta=0.0)
    after = [float(c.step().iter_best_history[-1]) for _ in range(5)]
    assert any(x != stuck for x in after)


@pytest.mark.parametrize("seed", range(3))
def test_beta_change_on_a_colony_repeating_its_tour(seed: int) -> None:
    """Default grid, a colony whose iteration best repeated 10 times: beta -> 0 changes the
    ants' tours at once (the weights of every choice change)."""
    c = _stagnated(ColonyParams(seed=seed))
    control = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(seed=seed))
    for _ in range(c.snapshot.iteration):
        control.step()
    c.set_params(beta=0.0)
    assert not np.array_equal(c.step().lengths, control.step().lengths)


@pytest.mark.parametrize("change", [{"alpha": 5.0}, {"rho": 0.05}, {"local_rate": 0.0},
                                    {"delta": 1.0}, {"epsilon": 5.0}, {"beta": 0.0}])
def test_live_changes_act_from_the_next_iteration(change: dict) -> None:
    """The next iteration's rule changes at once; the seeded runs diverge within 5 iterations."""
    p = ColonyParams(seed=4, iterations=200)
    a, b = Colony(S, T, PORTALS, OBSTACLES, p), Colony(S, T, PORTALS, OBSTACLES, p)
    for _ in range(30):
        sa, sb = a.step(), b.step()
    assert np.array_equal(sa.lengths, sb.lengths)
    # an ant on the best tour's point of link 2 choosing on link 3 (a row with pheromone)
    point = int(np.abs(sb.grid_values[1] - sb.best_lambdas[1]).argmin())
    before = b.transition_terms(2, point)
    b.set_params(**change)
    after = b.transition_terms(2, point)
    if set(change) & {"alpha", "beta", "epsilon"}:
        assert not np.allclose(before["probability"], after["probability"])
    if "delta" in change:
        assert after["q0"] > before["q0"]
    differs = []
    for _ in range(5):
        sa, sb = a.step(), b.step()
        differs.append(not np.array_equal(sa.lengths, sb.lengths)
                       or not np.array_equal(sa.pheromone, sb.pheromone))
    assert any(differs)


def test_start_equals_target() -> None:
    """Contract 3: S == T gives the one-point path of length 0, no division by zero."""
    for variant in ("classic", "improved"):
        p = ColonyParams(variant=variant, iterations=20, ants=5)
        with np.errstate(all="raise"):
            s = Colony(S, S, np.zeros((0, 2, 2)), OBSTACLES, p).run()
        assert s.best_length == 0.0 and np.array_equal(s.best_path, [S, S])
        # links whose points can all coincide with S: still no division by zero
        portals = np.array([[S, S + 1.0]])
        s = Colony(S, S, portals, (), p).run()
        assert s.best_length == 0.0 and np.isfinite(s.pheromone).all()


def test_paper_dynamics_ignore_beta_once_stagnated() -> None:
    """Why MMAS is on by default: with the paper's dynamics alone (pheromone floor 1e-9 tau0)
    a stagnated colony keeps its iteration best whatever beta says (the issue's observation)."""
    p = ColonyParams(seed=0, mmas="off", restart="off", local_search="off")
    c = _stagnated(p, repeat=20)
    stuck = float(c.snapshot.iter_best_history[-1])
    c.set_params(beta=0.0)
    assert all(float(c.step().iter_best_history[-1]) == stuck for _ in range(5))


def _distances(start, target, portals: np.ndarray, grid: int | str) -> np.ndarray:
    """The distances ``D (n + 1, G, G)`` of a colony's layered graph on ``grid``."""
    rows = np.tile(grid_lambdas(grid), (len(portals), 1))
    return layer_distances(layer_points(np.asarray(start, float), np.asarray(target, float),
                                        np.asarray(portals, float), rows))


def _tour_length(D: np.ndarray, idx: np.ndarray) -> float:
    return float(sum(D[k, idx[k], idx[k + 1]] for k in range(len(idx) - 1)))


def test_segment_shift_is_the_best_shift_of_any_run() -> None:
    """The vectorised scoring of every run l..r against a brute force over all runs."""
    D = _distances(S, T, PORTALS, ColonyParams().grid)
    n, G = len(PORTALS), D.shape[1]
    rng = np.random.default_rng(7)
    for trial in range(25):
        idx = np.zeros(n + 2, dtype=np.intp)
        idx[1:-1] = rng.integers(0, G, n) if trial % 3 else rng.integers(0, 2, n) * (G - 1)
        base = _tour_length(D, idx)
        best = 0.0
        for d in (1, -1):
            for lo in range(1, n + 1):
                for hi in range(lo, n + 1):
                    j = idx.copy()
                    j[lo : hi + 1] += d
                    if j[1:-1].min() >= 0 and j[1:-1].max() < G:
                        best = max(best, base - _tour_length(D, j))
        moved = idx.copy()
        assert segment_shift(D, moved) == (best > 0.0)
        assert base - _tour_length(D, moved) == pytest.approx(best, abs=1e-9)


def test_local_search_result_is_a_local_optimum() -> None:
    D = _distances(S, T, PORTALS, "paper")
    n, G = len(PORTALS), D.shape[1]
    rng = np.random.default_rng(3)
    for _ in range(10):
        idx = np.zeros(n + 2, dtype=np.intp)
        idx[1:-1] = rng.integers(0, G, n)
        edges = edge_ids(idx, G)
        start = float(D.reshape(-1).take(edges).sum())
        out, length = local_search(D, edges, start)
        assert length <= start
        assert length == pytest.approx(float(D.reshape(-1).take(out).sum()))
        best = np.zeros(n + 2, dtype=np.intp)
        best[1:-1] = out[:-1] % G
        for k in range(1, n + 1):  # no single point move shortens it
            for j in range(G):
                t = best.copy()
                t[k] = j
                assert _tour_length(D, t) >= length - 1e-9


@pytest.mark.parametrize("n, grid", [(1, 5), (2, 11), (6, "paper"), (13, 11), (30, 4)])
def test_list_descent_makes_the_numpy_descents_moves(n: int, grid: int | str) -> None:
    """The local search on Python lists (short routes) against the numpy reference: the same
    moves, bit for bit, from random tours and from tours at the grid's ends (shift limits);
    also on a symmetric corridor, where point moves and shifts tie."""
    rng = np.random.default_rng(n)
    ys = rng.uniform(-20.0, 20.0, n) if n != 13 else np.zeros(n)  # 13: a symmetric corridor
    portals = np.array([[(10.0 * (k + 1), y - 15.0), (10.0 * (k + 1), y + 15.0)]
                        for k, y in enumerate(ys)])
    D = _distances((0.0, 0.0), (10.0 * (n + 1), 3.0), portals, grid)
    G = D.shape[1]
    lists = distance_lists(D)
    for trial in range(30):
        idx = np.zeros(n + 2, dtype=np.intp)
        idx[1:-1] = rng.integers(0, G, n) if trial % 3 else rng.integers(0, 2, n) * (G - 1)
        ref = idx.copy()
        descend(D, ref)
        pts = idx.tolist()
        descend_lists(lists, pts)
        assert pts == ref.tolist()
        shifted_ref, shifted = idx.copy(), idx.tolist()
        assert segment_shift(D, shifted_ref) == segment_shift_lists(lists[0], shifted)
        assert shifted == shifted_ref.tolist()


def test_mmas_lower_limit_holds() -> None:
    c = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(iterations=60))
    for _ in range(60):
        snap = c.step()
        trail = c.state.trail
        assert snap.pheromone.min() >= trail.tau_min * (1 - 1e-12)
        assert trail.tau_min <= trail.tau_max
    off = Colony(S, T, PORTALS, OBSTACLES, ColonyParams(iterations=60, mmas="off")).run()
    assert off.pheromone.min() < snap.pheromone.min()  # the paper's dynamics let trails die


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 7), G=st.integers(2, 11), seed=st.integers(0, 2**31 - 1))
def test_colony_reaches_the_grid_optimum_on_random_corridors(n: int, G: int, seed: int) -> None:
    """Random corridors (no obstacles): the default colony, m 10 and Nc 100, ends at the exact
    grid optimum, and never below it (the yardstick is computed outside the colony)."""
    from planner.search.grid_optimum import grid_optimum

    rng = np.random.default_rng(seed)
    xs = np.sort(rng.uniform(0, 100, n))
    lower = np.stack([xs, rng.uniform(-30, 0, n)], axis=1)
    upper = np.stack([xs + rng.uniform(-5, 5, n), rng.uniform(0, 30, n)], axis=1)
    portals = np.stack([lower, upper], axis=1)
    s, t = np.array([-10.0, rng.uniform(-20, 20)]), np.array([110.0, rng.uniform(-20, 20)])
    g = grid_optimum(s, t, portals, grid_lambdas(G)).length
    snap = Colony(s, t, portals, (), ColonyParams(grid=G, ants=10, iterations=100,
                                                  seed=seed)).run()
    assert g * (1 - 1e-12) <= snap.best_length <= g * (1 + 1e-9)


def test_a_colony_too_large_for_memory_is_refused_in_one_line(capsys):
    """--grid 1001 on forest (31 links) asked for 3.3 GB; it is bad input now (exit 2)."""
    from planner.cli.main import main
    from planner.colony.constants import MAX_EDGES
    from planner.colony.graph import ColonyTooLarge, check_colony_size

    check_colony_size(6, 1001)  # the paper route at the largest grid still runs (7 M edges)
    with pytest.raises(ColonyTooLarge, match="use --grid 500 or less"):
        check_colony_size(31, 501)
    check_colony_size(31, 500)
    assert 32 * 500**2 <= MAX_EDGES < 32 * 501**2
    assert main(["solve", "forest", "--grid", "1001", "--ants", "2000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "32,064,032 edges" in err
