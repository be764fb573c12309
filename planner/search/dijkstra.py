"""Dijkstra's shortest path over the midpoint graph with the paper's sets M and N.

``dijkstra_steps`` yields one immutable step per node moved from N (tentative) to M (settled),
which is what the viewer animates; ``dijkstra`` runs the same steps to the end.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from planner.freespace.graph import MidpointGraph


@dataclass(frozen=True)
class DijkstraStep:
    """The state right after ``settled`` moved into M.

    ``order`` is M in settling order; ``dist`` and ``pred`` are the tentative distances and
    predecessors of every node (``inf`` / -1 where none yet).
    """

    settled: int
    order: tuple[int, ...]
    dist: tuple[float, ...]
    pred: tuple[int, ...]


@dataclass(frozen=True)
class DijkstraResult:
    """The route from S to T; ``reachable`` is False (and the path empty) when there is none."""

    reachable: bool
    length: float
    nodes: tuple[int, ...]
    names: tuple[str, ...]
    path: np.ndarray


def settle(graph: MidpointGraph) -> Iterator[tuple[int, list[int], list[float], list[int]]]:
    """Move nodes from N to M one at a time; yields the live (node, M, dist, pred) lists
    (the same lists every time, updated in place: copy what must outlive the next step)."""
    n = len(graph.names)
    dist = [math.inf] * n
    pred = [-1] * n
    settled = [False] * n
    src = graph.source
    dist[src] = 0.0
    heap = [(0.0, src)]
    order: list[int] = []
    while heap:
        d, u = heapq.heappop(heap)
        if settled[u] or d > dist[u]:
            continue
        settled[u] = True
        order.append(u)
        for v, w in graph.adjacency[u]:
            nd = d + w
            if not settled[v] and nd < dist[v]:
                dist[v] = nd
                pred[v] = u
                heapq.heappush(heap, (nd, v))
        yield u, order, dist, pred


def dijkstra_steps(graph: MidpointGraph) -> Iterator[DijkstraStep]:
    """Settle nodes one by one from M = {S} until N holds only unreachable nodes."""
    for u, order, dist, pred in settle(graph):
        yield DijkstraStep(settled=u, order=tuple(order), dist=tuple(dist), pred=tuple(pred))


def route_from(graph: MidpointGraph, step: DijkstraStep | None) -> DijkstraResult:
    """Read the S -> T route off the predecessors of a (final) step."""
    t = graph.sink
    if step is None or math.isinf(step.dist[t]):
        return DijkstraResult(False, math.inf, (), (), np.zeros((0, 2)))
    nodes = [t]
    while nodes[-1] != graph.source:
        nodes.append(step.pred[nodes[-1]])
    nodes.reverse()
    path = graph.points[nodes].copy()
    path.setflags(write=False)
    return DijkstraResult(True, float(step.dist[t]), tuple(nodes),
                          tuple(graph.names[i] for i in nodes), path)


def dijkstra(graph: MidpointGraph) -> DijkstraResult:
    """Shortest S -> T route; T unreachable gives ``reachable=False``, not an exception."""
    last = None
    for u, order, dist, pred in settle(graph):
        last = (u, order, dist, pred)
    if last is None:
        return route_from(graph, None)
    u, order, dist, pred = last
    return route_from(graph, DijkstraStep(u, tuple(order), tuple(dist), tuple(pred)))
