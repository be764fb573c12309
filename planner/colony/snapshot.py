"""What a colony reports: :class:`ColonySnapshot`, and the records it is built from.

:class:`BestSoFar` is the best tour so far, :class:`Records` the per-iteration histories and
the last iteration's tours; :func:`make_snapshot` copies them into a read-only snapshot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from planner.colony.graph import tour_indices
from planner.geometry import frozen, path_length

__all__ = ["BestSoFar", "ColonySnapshot", "LastIteration", "Records", "make_snapshot"]


@dataclass(frozen=True)
class ColonySnapshot:
    """The colony's state after one iteration (all arrays are read-only copies).

    Attributes:
        iteration: iterations done so far (1-based; the iteration this snapshot follows).
        lambdas: ``(m, n)`` every ant's lambdas in this iteration.
        tours: ``(m, n + 2, 2)`` every ant's tour points, S first and T last.
        lengths: ``(m,)`` tour lengths.
        iter_best: index of this iteration's best ant (lowest index on ties).
        iter_worst: index of this iteration's worst ant.
        best_length: best length so far (exactly ``path_length(best_path)``).
        best_lambdas: ``(n,)`` lambdas of the best so far.
        best_path: ``(n + 2, 2)`` points of the best so far.
        best_iteration: iteration in which ``best_length`` was first reached.
        pheromone: ``(n + 1, G, G)`` pheromone per layer pair after this iteration's updates
            (see the module docstring of planner/colony/colony.py for the layout).
        grid_values: ``(n, G)`` candidate lambdas per link used in this iteration.
        q0: the exploitation probability used in this iteration (0 for classic).
        history: ``(iteration,)`` best so far after each iteration.
        iter_best_history: ``(iteration,)`` iteration best length of each iteration (of the
            ants' own tours, before the local search).
        done: True once ``iteration == Nc``.
        stagnation: this iteration's stagnation measure in [0, 1]: one minus the normalised
            tour entropy of the ants' points (see :func:`tour_stagnation`); 0 = the ants'
            points are spread as evenly as m ants can spread over the grid, 1 = every ant
            walked the same tour.
        restarted: True if the pheromone was re-initialised after this iteration (the
            improved variant's stagnation response, ``--restart``).
        stagnation_history: ``(iteration,)`` the stagnation measure of each iteration.
        restarts: pheromone re-initialisations so far.
    """

    iteration: int
    lambdas: np.ndarray
    tours: np.ndarray
    lengths: np.ndarray
    iter_best: int
    iter_worst: int
    best_length: float
    best_lambdas: np.ndarray
    best_path: np.ndarray
    best_iteration: int
    pheromone: np.ndarray
    grid_values: np.ndarray
    q0: float
    history: np.ndarray
    iter_best_history: np.ndarray
    done: bool
    stagnation: float
    restarted: bool
    stagnation_history: np.ndarray
    restarts: int


@dataclass(eq=False)
class BestSoFar:
    """The best tour so far of a colony over ``n`` links.

    Attributes:
        length: its length as summed from D (what other tours' sums are compared with);
            exact: ``path_length(path)``, what is reported.
        idx: ``(n + 2,)`` its layer points; lambdas: ``(n,)``; path: ``(n + 2, 2)``.
        iteration: the iteration it was found (0: none yet).
    """

    n: int
    length: float = np.inf
    exact: float = np.inf
    iteration: int = 0
    idx: np.ndarray = field(init=False)
    lambdas: np.ndarray = field(init=False)
    path: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = self.n
        self.idx = np.zeros(n + 2, dtype=np.intp)
        self.lambdas = np.full(n, np.nan)
        self.path = np.zeros((n + 2, 2))

    def set_points(self, idx: np.ndarray, X: np.ndarray, grid: np.ndarray) -> None:
        """The best tour's layer points ``idx`` on the layer points ``X`` of ``grid``:
        sets idx, path, lambdas and exact (not ``length`` nor ``iteration``)."""
        layers = np.arange(self.n + 2)
        self.idx = idx
        self.path = X[layers, idx]
        self.lambdas = grid[layers[1:-1] - 1, idx[1:-1]]
        self.exact = path_length(self.path)


class LastIteration(NamedTuple):
    """The last iteration's tours, as a snapshot shows them (the buffers are the colony's; a
    tuple: one is made every iteration)."""

    E: np.ndarray
    lengths: np.ndarray
    iter_best: int
    iter_worst: int
    q0: float
    grid: np.ndarray
    X: np.ndarray


class Records:
    """Per-iteration histories of an ``iterations``-long run and the last iteration.

    Attributes: ``history`` (best so far, exact), ``iter_best`` (iteration best of the ants'
    own tours), ``stagnation``, each ``(iterations,)``, filled up to the current iteration;
    ``last``: :class:`LastIteration` or None before the first.
    """

    def __init__(self, iterations: int) -> None:
        self.history = np.empty(iterations)
        self.iter_best = np.empty(iterations)
        self.stagnation = np.empty(iterations)
        self.last: LastIteration | None = None


def make_snapshot(it: int, done: bool, records: Records, best: BestSoFar, tau: np.ndarray,
                  restarted: bool, restarts: int) -> ColonySnapshot:
    """The read-only snapshot of a colony after iteration ``it``."""
    last = records.last
    assert last is not None  # made after an iteration
    E, X, grid = last.E, last.X, last.grid
    n = E.shape[0] - 1
    idx = tour_indices(E, X.shape[1])
    tours = X[np.arange(n + 2)[None, :], idx]
    lambdas = grid[np.arange(n)[None, :], idx[:, 1:-1]]
    return ColonySnapshot(
        iteration=it,
        lambdas=frozen(lambdas),
        tours=frozen(tours),
        lengths=frozen(last.lengths),
        iter_best=last.iter_best,
        iter_worst=last.iter_worst,
        best_length=best.exact,
        best_lambdas=frozen(best.lambdas),
        best_path=frozen(best.path),
        best_iteration=best.iteration,
        pheromone=frozen(tau),
        grid_values=frozen(grid),
        q0=float(last.q0),
        history=frozen(records.history[:it]),
        iter_best_history=frozen(records.iter_best[:it]),
        done=done,
        stagnation=float(records.stagnation[it - 1]),
        restarted=restarted,
        stagnation_history=frozen(records.stagnation[:it]),
        restarts=restarts,
    )
