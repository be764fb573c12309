"""A planning query: S and T on a free-space model, answered with Dijkstra, both optima and the
best path of a lambda grid (the grid optimum)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from planner.freespace.build import FreeSpace
from planner.freespace.graph import MidpointGraph, attach_endpoints
from planner.search.dijkstra import DijkstraResult, dijkstra
from planner.search.funnel import corridor_optimum
from planner.search.grid_optimum import GridOptimum, grid_optimum
from planner.search.optimum import Optimum
from planner.search.visibility import global_optimum

_GRIDS_KEPT = 16
"""Grid optima a Route keeps (then it starts again): a run uses one or two grids."""


@dataclass(frozen=True)
class Route:
    """Everything a query produces; ``corridor``/``global_opt`` are None when there is no path.

    ``link_ids`` are the 0-based link lines the Dijkstra route crosses, in order, and
    ``portals`` those links' end points (end A then end B), the colony's input.

    The two optima are yardsticks a front end reveals later, and the global one needs the
    scene's visibility graph (seconds on a big scene): they are worked out when first read
    (then kept), so that an edit's new links and Dijkstra route show at once. The grid
    optimum of a lambda grid (:meth:`grid_optimum`) is kept likewise, per grid.
    """

    start: tuple[float, float]
    target: tuple[float, float]
    graph: MidpointGraph
    dijkstra: DijkstraResult
    link_ids: tuple[int, ...]
    portals: np.ndarray
    free_space: FreeSpace = field(repr=False, compare=False)
    # grid_optimum's answers by lambda grid (shape, bytes); the only state a Route changes,
    # and only by adding what a pure function of its fields gives.
    _grids: dict[tuple[tuple[int, ...], bytes], GridOptimum] = field(
        default_factory=dict, init=False, repr=False, compare=False)

    @property
    def reachable(self) -> bool:
        """True when T can be reached from S."""
        return self.dijkstra.reachable

    @cached_property
    def corridor(self) -> Optimum | None:
        """The shortest path crossing the Dijkstra route's link lines in order (funnel)."""
        if not self.reachable:
            return None
        return corridor_optimum(self.start, self.target, self.portals,
                                self.free_space.local.frame)

    @cached_property
    def global_opt(self) -> Optimum | None:
        """The shortest collision-free path (visibility graph), or None without a path."""
        if not self.reachable:
            return None
        # The corridor is a free path, so its length bounds the search for the global one.
        corridor = self.corridor
        assert corridor is not None  # T is reachable: there is a corridor
        return global_optimum(self.free_space.scene, self.start, self.target,
                              bound=corridor.length)

    def grid_optimum(self, lambdas: np.ndarray) -> GridOptimum:
        """The shortest path through the Dijkstra corridor's links whose points all lie on the
        lambda grid ``lambdas`` (``(G,)``, or one row per link): the best any colony on that
        grid can find (the colony never sees it). Worked out once per grid, then kept.

        The grid's lambdas, not a grid value (``11``, ``"paper"``): those are the colony's
        (``planner.colony.colony.grid_lambdas``); ``planner.runs.pipeline.grid_yardstick``
        takes either.

        Raises:
            ValueError: for an unreachable route or a malformed grid.
        """
        if not self.reachable:
            raise ValueError("no path from S to T: no grid optimum")
        lam = np.asarray(lambdas, dtype=float)
        key = (lam.shape, lam.tobytes())
        hit = self._grids.get(key)
        if hit is None:
            hit = grid_optimum(self.start, self.target, self.portals, lam)
            if len(self._grids) >= _GRIDS_KEPT:  # a viewer's grid slider makes many
                self._grids.clear()
            self._grids[key] = hit
        return hit


def plan_route(fs: FreeSpace, start: Sequence[float], target: Sequence[float]) -> Route:
    """Attach S and T and run Dijkstra (the corridor and global optima follow on demand).

    S and T equal to the free space's own scene's were checked when that scene was made (a
    file's load, ``with_endpoints``, the configuration scene): they are not checked again.

    Raises SceneError if S or T lies inside an obstacle or outside the bounds.
    """
    own = fs.scene
    same = _same_point(start, own.start) and _same_point(target, own.target)
    scene = own if same else own.with_endpoints(start, target)
    graph = attach_endpoints(fs, scene.start, scene.target)
    dj = dijkstra(graph)
    n = len(fs.links)
    if not dj.reachable:
        empty = np.zeros((0, 2, 2))
        empty.setflags(write=False)
        return Route(scene.start, scene.target, graph, dj, (), empty, fs)
    link_ids = tuple(i for i in dj.nodes if i < n)
    portals = fs.links[list(link_ids)].copy() if link_ids else np.zeros((0, 2, 2))
    portals.setflags(write=False)
    return Route(scene.start, scene.target, graph, dj, link_ids, portals, fs)


def _same_point(p: Any, q: Sequence[float]) -> bool:
    """``p`` is the point ``q``; anything that is not a pair of numbers is not (and is left to
    :meth:`Scene.with_endpoints` to refuse in one line)."""
    try:
        return len(p) == 2 and float(p[0]) == q[0] and float(p[1]) == q[1]
    except (TypeError, ValueError, OverflowError):
        return False
