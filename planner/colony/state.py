"""A colony's run state, grouped by the phase that owns it, and how a (re)start makes it.

:class:`ColonyState` is everything an iteration changes: the layered graph of the current grid
(graph.py), the ants' buffers and draws (construct.py), the pheromone (pheromone.py), the local
search of this grid (local_search.py), the stagnation measure and restart control
(stagnation.py), the best so far and the histories (snapshot.py), the refine windows
(refine.py). :func:`new_state` makes it at iteration 0, in named steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.colony.construct import Ants
from planner.colony.graph import (
    Layers,
    build_layers,
    check_colony_size,
    grid_lambdas,
    initial_path_edges,
)
from planner.colony.local_search import LocalSearch
from planner.colony.params import ColonyParams
from planner.colony.pheromone import Pheromone
from planner.colony.refine import RefineWindows
from planner.colony.snapshot import BestSoFar, Records
from planner.colony.stagnation import SearchControl, Stagnation

__all__ = ["ColonyState", "ColonyProblem", "new_state"]


@dataclass(frozen=True, eq=False)
class ColonyProblem:
    """What a colony refines: S, T, the portals ``(n, 2, 2)``, the obstacles (for d(j, b)),
    ``d_st``, the straight S-T distance (1 if S == T: the heuristic's scale), and ``n``, the
    number of link lines (read every iteration: a field, not a property)."""

    start: np.ndarray
    target: np.ndarray
    portals: np.ndarray
    obstacles: tuple[Any, ...]
    d_st: float
    n: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n", len(self.portals))


@dataclass(eq=False)
class ColonyState:
    """Everything a colony's iterations change (see the module docstring).

    ``iteration`` is the iterations done; ``initial_edges`` the initial path's tour (ant 0 of
    iteration 1); ``local_search`` is remade with the layers (it caches on their distances).
    """

    rng: np.random.Generator
    G: int
    layers: Layers
    local_search: LocalSearch
    ants: Ants
    trail: Pheromone
    stagnation: Stagnation
    control: SearchControl
    best: BestSoFar
    records: Records
    windows: RefineWindows
    initial_edges: np.ndarray
    iteration: int = 0

    def set_layers(self, layers: Layers) -> None:
        """A new grid's layered graph (and its local search)."""
        self.layers = layers
        self.local_search = LocalSearch(layers.D)


def first_grid(n: int, grid: int | str) -> np.ndarray:
    """``(n, G)``: every link gets the parameter's lambda grid; refused if too large."""
    base = grid_lambdas(grid)
    check_colony_size(n, len(base))
    return np.tile(base, (n, 1))


def layers_for(problem: ColonyProblem, grid: np.ndarray, params: ColonyParams, refines: int,
               best_path: np.ndarray) -> Layers:
    """The layered graph of ``problem`` on ``grid``."""
    return build_layers(problem.start, problem.target, problem.portals, grid,
                        problem.obstacles, params, problem.d_st, refines, best_path)


def new_state(problem: ColonyProblem, params: ColonyParams) -> ColonyState:
    """A colony at iteration 0: a new generator from the seed, the first grid and its
    layered graph, pheromone at tau0, empty records."""
    p = params
    n = problem.n
    rng = np.random.default_rng(p.seed)
    grid = first_grid(n, p.grid)
    G = grid.shape[1]
    best = BestSoFar(n)
    windows = RefineWindows(n)
    layers = layers_for(problem, grid, p, windows.refines, best.path)
    return ColonyState(
        rng=rng, G=G, layers=layers, local_search=LocalSearch(layers.D),
        ants=Ants(n, G, p), trail=Pheromone(n, G, p.ants, p.tau0),
        stagnation=Stagnation(n, G, p.ants), control=SearchControl(n), best=best,
        records=Records(p.iterations), windows=windows,
        initial_edges=initial_path_edges(grid))
