"""A planning query: S and T on a free-space model, answered with Dijkstra and both optima."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.dijkstra import DijkstraResult, dijkstra
from planner.freespace import FreeSpace
from planner.graph import MidpointGraph, attach_endpoints
from planner.optimum import Optimum, corridor_optimum, global_optimum


@dataclass(frozen=True)
class Route:
    """Everything a query produces; ``corridor``/``global_opt`` are None when there is no path.

    ``link_ids`` are the 0-based link lines the Dijkstra route crosses, in order, and
    ``portals`` those links' end points (end A then end B), the colony's input.
    """

    start: tuple[float, float]
    target: tuple[float, float]
    graph: MidpointGraph
    dijkstra: DijkstraResult
    link_ids: tuple[int, ...]
    portals: np.ndarray
    corridor: Optimum | None
    global_opt: Optimum | None

    @property
    def reachable(self) -> bool:
        """True when T can be reached from S."""
        return self.dijkstra.reachable


def plan_route(fs: FreeSpace, start: Sequence[float], target: Sequence[float]) -> Route:
    """Attach S and T, run Dijkstra, and compute the corridor and global optima.

    Raises SceneError if S or T lies inside an obstacle or outside the bounds.
    """
    scene = fs.scene.with_endpoints(start, target)
    graph = attach_endpoints(fs, scene.start, scene.target)
    dj = dijkstra(graph)
    n = len(fs.links)
    if not dj.reachable:
        empty = np.zeros((0, 2, 2))
        empty.setflags(write=False)
        return Route(scene.start, scene.target, graph, dj, (), empty, None, None)
    link_ids = tuple(i for i in dj.nodes if i < n)
    portals = fs.links[list(link_ids)].copy() if link_ids else np.zeros((0, 2, 2))
    portals.setflags(write=False)
    corridor = corridor_optimum(scene.start, scene.target, portals, fs.local.frame)
    # The corridor is a free path, so its length bounds the search for the global one.
    glob = global_optimum(fs.scene, scene.start, scene.target, bound=corridor.length)
    return Route(scene.start, scene.target, graph, dj, link_ids, portals, corridor, glob)
