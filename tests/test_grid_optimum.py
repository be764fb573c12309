"""The exact grid optimum (planner/search/grid_optimum.py) and the gaps of `antlink solve`."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from planner.cli.main import main
from planner.colony.graph import PAPER_GRID, grid_lambdas
from planner.formats.load import list_scenes
from planner.geometry import path_length
from planner.search.grid_optimum import gap_decomposition, grid_optimum


def brute_force(start, target, portals, grid) -> float:
    """Every grid path enumerated (G^n of them)."""
    s, t = np.asarray(start, float), np.asarray(target, float)
    a, b = portals[:, 0], portals[:, 1]
    best = np.inf
    for lam in itertools.product(grid, repeat=len(portals)):
        pts = a + (b - a) * np.asarray(lam)[:, None]
        best = min(best, path_length(np.vstack([s, pts, t])))
    return best


def independent_dp(start, target, portals, grid) -> float:
    """A second DP, written the other way round (backward from T, scalar loops)."""
    layers = [[np.asarray(target, float)]]
    for p in portals[::-1]:
        layers.append([p[0] + (p[1] - p[0]) * g for g in grid])
    layers.append([np.asarray(start, float)])
    cost = [0.0]
    for k in range(1, len(layers)):
        cost = [min(c + float(np.hypot(*(q - r))) for c, r in zip(cost, layers[k - 1]))
                for q in layers[k]]
    return cost[0]


@pytest.mark.parametrize("seed", range(12))
def test_against_brute_force_on_random_routes(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 5))
    G = int(rng.integers(2, 6))
    portals = rng.uniform(-50, 50, size=(n, 2, 2))
    s, t = rng.uniform(-60, 60, 2), rng.uniform(-60, 60, 2)
    grid = np.sort(rng.uniform(0, 1, G)) if seed % 2 else np.linspace(0, 1, G)
    g = grid_optimum(s, t, portals, grid)
    assert g.length == pytest.approx(brute_force(s, t, portals, grid), rel=1e-12)
    assert g.length == path_length(g.path)
    assert g.path.shape == (n + 2, 2) and np.array_equal(g.path[0], s)
    np.testing.assert_array_equal(g.lambdas, grid[g.indices])
    assert not g.path.flags.writeable


def test_per_link_grids_and_degenerate_routes() -> None:
    portals = np.array([[(0, 0), (0, 10)], [(5, 0), (5, 10)]], float)
    grids = np.array([[0.0, 0.5, 1.0], [0.2, 0.4, 0.9]])
    g = grid_optimum((-5, 5), (10, 5), portals, grids)
    assert g.lambdas.tolist() == [0.5, 0.4]
    zero = grid_optimum((1, 1), (1, 1), np.zeros((0, 2, 2)), grid_lambdas(11))
    assert zero.length == 0.0 and zero.path.shape == (2, 2)
    with pytest.raises(ValueError, match="grid"):
        grid_optimum((0, 0), (1, 1), portals, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="portals"):
        grid_optimum((0, 0), (1, 1), np.zeros((2, 2)), grid_lambdas(3))


def test_paper_grid_optimum() -> None:
    """173.8157: the best the paper grid holds (the paper's 173.8837 is one of its paths)."""
    from tests.test_aco import PORTALS, S, T

    g = grid_optimum(S, T, PORTALS, PAPER_GRID)
    assert g.length == pytest.approx(173.8157406, abs=1e-6)
    assert g.length == pytest.approx(independent_dp(S, T, PORTALS, PAPER_GRID), rel=1e-12)
    assert grid_optimum(S, T, PORTALS, grid_lambdas(11)).length == pytest.approx(
        168.3719413699133, rel=1e-12)


def test_gap_decomposition_chains() -> None:
    g = gap_decomposition(229.0, 173.8, 168.4, 168.4, 174.0)
    chain = (1 + g["dijkstra_to_grid"] / 100) * (1 + g["grid_to_corridor"] / 100) * (
        1 + g["corridor_to_global"] / 100)
    assert chain == pytest.approx(1 + g["dijkstra_to_global"] / 100, rel=1e-12)
    assert g["colony_to_grid"] == pytest.approx(100 * (174.0 / 173.8 - 1))
    assert gap_decomposition(0.0, 0.0, 0.0, 0.0, 0.0)["colony_to_grid"] == 0.0
    assert "colony_to_grid" not in gap_decomposition(2.0, 1.0, 1.0, 1.0)


@pytest.mark.parametrize("name", [p.stem for p in list_scenes()])
@pytest.mark.parametrize("grid", ["11", "paper", "7"])
def test_solve_json_grid_optimum_is_an_independent_dp(capsys, name: str, grid: str) -> None:
    """optimum.grid_length from the CLI equals a DP over the JSON's links and route."""
    assert main(["solve", name, "--json", "--no-colony", "--grid", grid]) == 0
    r = json.loads(capsys.readouterr().out)
    links = np.asarray(r["links"], float)
    portals = links[[k - 1 for k in r["dijkstra"]["links"]]]
    values = grid_lambdas(grid if grid == "paper" else int(grid))
    expect = independent_dp(r["start"], r["target"], portals, values)
    opt = r["optimum"]
    assert opt["grid_length"] == pytest.approx(expect, rel=1e-12)
    assert opt["grid_length"] == pytest.approx(path_length(np.asarray(opt["grid_path"])))
    assert len(opt["grid_lambdas"]) == len(portals)
    assert opt["global_length"] - 1e-9 <= opt["corridor_length"] <= opt["grid_length"] + 1e-9
    if grid != "paper":  # odd grids hold lambda 0.5: the Dijkstra path is a grid path
        assert opt["grid_length"] <= r["dijkstra"]["length"] + 1e-9
    gaps = r["gaps"]
    assert set(gaps) == {"dijkstra_to_grid", "grid_to_corridor", "corridor_to_global",
                         "dijkstra_to_global", "corridor_to_best_corridor",
                         "best_corridor_to_global"}


def test_solve_gaps_with_colony(capsys) -> None:
    assert main(["solve", "paper", "--json", "--grid", "paper", "--ants", "10"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["gaps"]["colony_to_grid"] == pytest.approx(
        100 * (r["aco"]["length"] / r["optimum"]["grid_length"] - 1))
    assert r["aco"]["length"] >= r["optimum"]["grid_length"] - 1e-9
    assert main(["solve", "paper"]) == 0
    table = capsys.readouterr().out
    assert "grid optimum" in table and "colony->grid" in table


def test_solve_switches_back_to_the_paper_dynamics(capsys) -> None:
    """--restart/--mmas/--local-search off: the paper's dynamics, which stagnate on this seed."""
    base = ["solve", "paper", "--json", "--grid", "paper", "--ants", "10", "--seed", "0"]
    assert main(base) == 0
    ours = json.loads(capsys.readouterr().out)
    assert main([*base, "--restart", "off", "--mmas", "off", "--local-search", "off"]) == 0
    paper = json.loads(capsys.readouterr().out)
    assert ours["gaps"]["colony_to_grid"] == pytest.approx(0.0, abs=1e-9)
    assert paper["aco"]["restarts"] == 0 and ours["aco"]["restarts"] > 0
    assert max(paper["aco"]["stagnation_history"][-100:]) == 1.0  # every ant on one tour
    assert max(ours["aco"]["stagnation_history"][-100:]) < 0.9
