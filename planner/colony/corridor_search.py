"""Beyond the Dijkstra corridor: colonies on K distinct corridors (issue 11).

The paper's colony can at best reach the *corridor optimum* of the link lines Dijkstra's
route crosses. Here the colony explores up to K distinct corridors (distinct link sequences
from S to T) and returns the best path over all of them:

1. **Candidates** (:func:`planner.search.corridors.candidate_corridors`): corridor 0 is always
   the Dijkstra corridor (the paper's), the others the next shortest link sequences of a finer
   MAKLINK graph (Yen's K shortest simple paths; that module says how).
2. **Budget** (:class:`CorridorSearch`): successive halving, so K corridors cost about twice
   one colony, not K times. Every corridor gets a colony with the run's parameters; all step
   in lockstep until iteration ``pilot``; then the better half (by the colony's own best
   length) goes on to ``2 pilot``, the better half of those to ``4 pilot``, and so on until
   one is left, which runs to the budget Nc. Colonies are never restarted, so the survivor's
   run is exactly the run a lone colony with its seed would make.
3. **Winner**: the shortest path any colony found.

Nothing here reads the corridor or global optimum (they are yardsticks, reported beside the
result): the selection comes from the colonies' own results.

Seeds: corridor 0 uses the run's seed itself, so K = 1 is the plain colony bit for bit and,
for any K, corridor 0's colony is the one K = 1 would run. Corridor k >= 1 uses the k-th child
of ``numpy.random.SeedSequence(seed).spawn(K)``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.colony.colony import Colony, colony_result
from planner.colony.params import ColonyParams
from planner.colony.snapshot import ColonySnapshot
from planner.search.corridors import Corridor

__all__ = ["CorridorSnapshot", "CorridorSearch", "corridor_seeds", "pilot_iterations",
           "run_corridors"]


def corridor_seeds(seed: int, count: int) -> tuple[int, ...]:
    """The ``count`` corridors' colony seeds: the run's own for corridor 0, then the first
    32-bit word of each of ``SeedSequence(seed).spawn(count)[1:]``."""
    children = np.random.SeedSequence(int(seed)).spawn(count)[1:]
    return (int(seed),) + tuple(int(c.generate_state(1, dtype=np.uint32)[0])
                                for c in children)


def pilot_iterations(iterations: int, count: int) -> int:
    """The first elimination's iteration: Nc / (2 K), at least 1 (see CorridorSearch)."""
    return max(1, iterations // (2 * count))


# ---------------------------------------------------------------- the search (budget)


@dataclass(frozen=True)
class CorridorSnapshot:
    """The corridor search after one step (immutable).

    Attributes:
        iteration: steps done (the survivors' colony iteration).
        corridors: the candidates, in rank order.
        snapshots: each corridor's latest colony snapshot (None before its first step).
        alive: which corridors are still stepping.
        leader: index of the corridor with the best length so far (lowest index on ties).
        best_length: the best length over all corridors.
        done: True when the survivor has spent the budget.
    """

    iteration: int
    corridors: tuple[Corridor, ...]
    snapshots: tuple[ColonySnapshot | None, ...]
    alive: tuple[bool, ...]
    leader: int
    best_length: float
    done: bool

    @property
    def best(self) -> ColonySnapshot | None:
        """The leading corridor's colony snapshot."""
        return self.snapshots[self.leader]


class CorridorSearch:
    """Colonies on K candidate corridors under one budget (successive halving).

    Args:
        start, target: S and T.
        corridors: from :func:`planner.search.corridors.candidate_corridors` (corridor 0
            first).
        obstacles: for the improved variant's obstacle factor.
        params: the run's colony parameters (its ``iterations`` is the budget Nc).

    With one corridor this is exactly one :class:`~planner.colony.colony.Colony` with ``params``.
    """

    def __init__(self, start: Sequence[float], target: Sequence[float],
                 corridors: Sequence[Corridor], obstacles: Sequence[Any] = (),
                 params: ColonyParams | None = None) -> None:
        self._params = params if params is not None else ColonyParams()
        self.corridors = tuple(corridors)
        if not self.corridors:
            raise ValueError("a corridor search needs at least one corridor")
        k = len(self.corridors)
        seeds = corridor_seeds(self._params.seed, k)
        self.colonies = [
            Colony(start, target, c.portals, obstacles, self._params.replace(seed=seeds[i]))
            for i, c in enumerate(self.corridors)]
        self._alive = [True] * k
        self._snaps: list[ColonySnapshot | None] = [None] * k
        self._next_cut = pilot_iterations(self._params.iterations, k)
        self._iteration = 0

    @property
    def done(self) -> bool:
        """True once the surviving colony has spent the budget."""
        return all(c.done for c, a in zip(self.colonies, self._alive) if a)

    @property
    def alive(self) -> tuple[bool, ...]:
        """Which corridors still step."""
        return tuple(self._alive)

    def step(self) -> CorridorSnapshot:
        """One iteration of every surviving colony, then the elimination if it is due."""
        for i, colony in enumerate(self.colonies):
            if self._alive[i] and not colony.done:
                self._snaps[i] = colony.step()
        self._iteration = max(s.iteration for s, a in zip(self._snaps, self._alive)
                              if a and s is not None)
        if self._iteration >= self._next_cut and sum(self._alive) > 1:
            self._eliminate()
        return self.snapshot

    def run(self) -> CorridorSnapshot:
        """Run to the end and return the final snapshot: the same as stepping there, but each
        colony runs straight to the next elimination (no snapshot per iteration)."""
        nc = self._params.iterations
        while True:
            alive = [i for i, a in enumerate(self._alive) if a]
            until = nc if len(alive) == 1 else min(self._next_cut, nc)
            for i in alive:
                self._snaps[i] = self.colonies[i].run_until(until)
            self._iteration = max(self._stepped(i).iteration for i in alive)
            if self._iteration >= self._next_cut and len(alive) > 1:
                self._eliminate()
            if self.done:
                return self.snapshot

    def set_params(self, **changes: Any) -> bool:
        """Apply live (non-structural) changes to every colony; returns False (none restarts).

        A structural change (grid, seed, corridors, ...) is the caller's to handle by building
        a new search: this method refuses it with ValueError, so colonies never fall out of
        step.

        Raises:
            ValueError: for a structural change, an unknown name or an out-of-range value.
        """
        new = self._params.replace(**changes)
        if self._params.changed_structural(new):
            raise ValueError("structural change: start a new corridor search")
        self._params = new
        for colony in self.colonies:
            colony.set_params(**changes)
        return False

    @property
    def snapshot(self) -> CorridorSnapshot:
        """The search now."""
        lengths = [s.best_length if s is not None else math.inf for s in self._snaps]
        leader = int(np.argmin(lengths))
        return CorridorSnapshot(self._iteration, self.corridors, tuple(self._snaps),
                                tuple(self._alive), leader, float(lengths[leader]), self.done)

    def _stepped(self, i: int) -> ColonySnapshot:
        """Colony ``i``'s latest snapshot, once it has stepped (every alive colony has when
        run and step read the iteration and eliminate)."""
        snap = self._snaps[i]
        assert snap is not None, f"colony {i} has not stepped"
        return snap

    def _eliminate(self) -> None:
        alive = [i for i, a in enumerate(self._alive) if a]
        # the colonies' own best lengths; ties keep the lower rank (the Dijkstra corridor)
        ranked = sorted(alive, key=lambda i: (self._stepped(i).best_length, i))
        for i in ranked[(len(alive) + 1) // 2:]:
            self._alive[i] = False
        self._next_cut *= 2


def run_corridors(start: Sequence[float], target: Sequence[float],
                  corridors: Sequence[Corridor], obstacles: Sequence[Any] = (),
                  params: ColonyParams | None = None) -> tuple[dict[str, Any], list[dict]]:
    """Run a corridor search to the end: the CLI's ``"aco"`` object and its corridors.

    ``"aco"`` has the keys of :func:`planner.colony.colony.run_colony` for the winning
    corridor's colony
    (its seed, its history, which ends where it was eliminated if it was), plus ``corridor``
    (the winner's rank) and ``iterations_total`` (colony iterations over all corridors: the
    budget spent); ``elapsed_s`` is the whole search's time (colonies' set-up and
    iterations). Each corridor's entry: ``rank, links`` (1-based link numbers),
    ``estimate, colony_length, iterations, seed``.
    """
    params = params if params is not None else ColonyParams()
    t0 = time.perf_counter()
    search = CorridorSearch(start, target, corridors, obstacles, params)
    final = search.run()
    elapsed = time.perf_counter() - t0
    win = final.leader
    snap = final.snapshots[win]
    assert snap is not None
    aco = colony_result(search.colonies[win], snap, elapsed)
    aco.update({
        "corridor": win,
        "iterations_total": int(sum(s.iteration for s in final.snapshots if s is not None)),
    })
    rows = [{
        "rank": c.rank,
        "links": [i + 1 for i in c.link_ids],
        "estimate": c.estimate,
        "colony_length": float(s.best_length) if s is not None else None,
        "iterations": int(s.iteration) if s is not None else 0,
        "seed": search.colonies[k].params.seed,
    } for k, (c, s) in enumerate(zip(final.corridors, final.snapshots))]
    return aco, rows
