"""Candidate corridors: distinct link sequences from S to T, the Dijkstra corridor first.

Corridor 0 is always the Dijkstra corridor (the paper's). The others are the next shortest link
sequences of a *finer* MAKLINK graph (Yen's K shortest simple paths, identity = the link
sequence): every link line carries ``POSITIONS`` points (its two ends and three inner points) per
direction of crossing instead of its midpoint only, and a point that entered a convex cell is
joined to the points of the cell's other links (:class:`_FineGraph`, the crossing graph). Link
ends are obstacle vertices, so a path of this graph can hug the corners the way a shortest path
does; on the midpoint graph of a forest of obstacles the K shortest paths are near copies of one
another (docs/algorithm.md, "Corridors", has the measurements).

Nothing here reads the corridor or global optimum: the candidates come from the finer graph's
lengths. The colonies that search them are ``planner.colony.corridor_search``'s.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planner.search.grid_optimum import grid_optimum

if TYPE_CHECKING:
    from planner.freespace.build import FreeSpace
    from planner.search.route import Route

__all__ = ["Corridor", "candidate_corridors", "POSITIONS"]

POSITIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Points per link line of the finer graph: both ends (obstacle vertices) and the midpoint."""


@dataclass(frozen=True)
class Corridor:
    """A candidate corridor: the 0-based ``link_ids`` it crosses in order, their ``portals``
    ``(n, 2, 2)``, its ``rank`` (0 = the Dijkstra corridor, then Yen's order) and
    ``estimate``, the length of its shortest polyline through the ``POSITIONS`` points of its
    links (a free path, so an upper bound of its optimum; reported, not used to choose)."""

    rank: int
    link_ids: tuple[int, ...]
    portals: np.ndarray
    estimate: float



class _FineGraph:
    """The crossing graph: ``len(POSITIONS)`` points per link and direction, as edge arrays.

    Node ``(2 l + d) P + p`` is position p of link l, crossed *into* its cell
    ``link_cells[l][d]``; S is ``2 n P``, T is ``2 n P + 1``. From a node that entered cell c,
    edges lead to every point of every other link of c, crossed out of c. So every path
    crosses each link it lists (it never touches a link and turns back into the same cell,
    which the midpoint graph allows and which is never shorter), and its length is that of a
    free polyline through its links (each step lies in one convex cell). Each edge remembers
    its link-level pair (links 0..n-1, S = n, T = n + 1), so Yen can remove link-level nodes
    and edges.
    """

    def __init__(self, free_space: FreeSpace, start: Sequence[float], target: Sequence[float]
                 ) -> None:
        links = np.asarray(free_space.links, dtype=float).reshape(-1, 2, 2)
        n = len(links)
        P = len(POSITIONS)
        lam = np.asarray(POSITIONS)
        link_points = (links[:, 0, None, :]
                       + (links[:, 1] - links[:, 0])[:, None, :] * lam[None, :, None])
        self.n, self.P = n, P
        self.s, self.t = 2 * n * P, 2 * n * P + 1
        self.size = 2 * n * P + 2
        link_cells: list[list[int]] = [[] for _ in range(n)]
        for c, ids in enumerate(free_space.cell_links):
            for i in ids:
                link_cells[i].append(c)
        s_cells = set(free_space.cells_at(start))
        t_cells = set(free_space.cells_at(target))
        # link-level steps (from link, its direction, to link, its direction); -1 = S / T
        steps: list[tuple[int, int, int, int]] = []
        for c, ids in enumerate(free_space.cell_links):
            out = [(j, 1 - link_cells[j].index(c)) for j in ids if len(link_cells[j]) == 2]
            for i in ids:
                d_in = link_cells[i].index(c)
                steps += [(i, d_in, j, dj) for j, dj in out if j != i]
            if c in s_cells:
                steps += [(-1, 0, j, dj) for j, dj in out]
            if c in t_cells:
                steps += [(i, link_cells[i].index(c), -1, 0) for i in ids]
        steps = sorted(set(steps))
        st = np.asarray(steps, dtype=np.intp).reshape(-1, 4)
        ar = np.arange(P)
        pts = np.vstack([link_points.repeat(2, axis=0).reshape(-1, 2),
                         np.asarray(start, dtype=float), np.asarray(target, dtype=float)])
        inner = st[(st[:, 0] >= 0) & (st[:, 2] >= 0)]
        from_s = st[st[:, 0] < 0]
        to_t = st[st[:, 2] < 0]
        groups = [
            (inner[:, 0, None, None], inner[:, 2, None, None],
             (2 * inner[:, 0, None, None] + inner[:, 1, None, None]) * P + ar[None, :, None],
             (2 * inner[:, 2, None, None] + inner[:, 3, None, None]) * P + ar[None, None, :]),
            (np.full((len(from_s), 1), n), from_s[:, 2, None], np.full((len(from_s), 1), self.s),
             (2 * from_s[:, 2, None] + from_s[:, 3, None]) * P + ar[None, :]),
            (to_t[:, 0, None], np.full((len(to_t), 1), n + 1),
             (2 * to_t[:, 0, None] + to_t[:, 1, None]) * P + ar[None, :],
             np.full((len(to_t), 1), self.t)),
        ]
        flat = [[np.broadcast_to(x, np.broadcast_shapes(*(y.shape for y in g))).ravel()
                 for x in g] for g in groups]
        lu, lv, eu, ev = (np.concatenate([f[k] for f in flat]).astype(np.intp)
                          for k in range(4))
        if s_cells & t_cells:  # one cell holds both: the straight step S -> T
            lu, lv = np.append(lu, n), np.append(lv, n + 1)
            eu, ev = np.append(eu, self.s), np.append(ev, self.t)
        self.points = pts
        d = pts[eu] - pts[ev]
        # a zero-length edge (two links sharing a vertex) must stay an edge for csgraph
        w = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
        # one CSR layout for every search; a removed edge gets weight inf (csgraph then
        # never relaxes it), so a spur search costs one data copy, not a matrix build
        order = np.lexsort((ev, eu))
        self.eu, self.ev, self.lu, self.lv, self.w = (x[order] for x in (eu, ev, lu, lv, w))
        self._indptr = np.searchsorted(self.eu, np.arange(self.size + 1)).astype(np.int32)
        self._indices = self.ev.astype(np.int32)

    def link_of(self, node: int) -> int:
        """Link-level node of a product node."""
        if node == self.s:
            return self.n
        if node == self.t:
            return self.n + 1
        return node // (2 * self.P)

    def shortest(self, source: int, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances and predecessors from ``source`` over the edges where ``keep``."""
        # scipy is imported here, not with the module: solve with K = 1 never needs it
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

        data = np.where(keep, self.w, np.inf)
        m = csr_matrix((data, self._indices, self._indptr), shape=(self.size, self.size))
        return csgraph_dijkstra(m, directed=True, indices=source, return_predecessors=True)


def _path_to(pred: np.ndarray, source: int, node: int) -> list[int]:
    out = [node]
    while node != source:
        node = int(pred[node])
        if node < 0:
            return []
        out.append(node)
    return out[::-1]


def _sequence_length(points: np.ndarray, path: Sequence[int]) -> float:
    p = points[list(path)]
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def candidate_corridors(free_space: FreeSpace, route: Route, count: int) -> tuple[Corridor, ...]:
    """Up to ``count`` distinct corridors: the Dijkstra one first, then Yen's order.

    Args:
        free_space: the scene's :class:`~planner.freespace.build.FreeSpace` (links and cells).
        route: the query's :class:`~planner.search.route.Route` (its midpoint graph with S and T,
            and the Dijkstra route's links: corridor 0).
        count: K >= 1.

    Candidates are simple (no link twice) and cross every link they list (the crossing
    graph cannot touch a link and turn back). Fewer come back when S and T are joined by
    fewer such link sequences.
    """
    links = np.asarray(free_space.links, dtype=float).reshape(-1, 2, 2)
    fine = _FineGraph(free_space, route.start, route.target)
    lam = np.asarray(POSITIONS)

    def make(rank: int, ids: Sequence[int]) -> Corridor:
        portals = links[list(ids)].copy() if len(ids) else np.zeros((0, 2, 2))
        portals.setflags(write=False)
        # the estimate: the shortest polyline through these links on the same 5 points
        estimate = grid_optimum(route.start, route.target, portals, lam).length
        return Corridor(rank, tuple(int(i) for i in ids), portals, float(estimate))

    out = [make(0, tuple(route.link_ids))]
    if count <= 1:
        return tuple(out)
    seen = {out[0].link_ids}
    for ids in _yen(fine, 2 * count + 4):
        if ids not in seen:
            seen.add(ids)
            out.append(make(len(out), ids))
            if len(out) >= count:
                break
    return tuple(out)


def _yen(fine: _FineGraph, count: int) -> Iterator[tuple[int, ...]]:
    """Yen's K shortest simple paths of the finer graph, distinct as link sequences.

    Yields link-id tuples (S and T stripped) in order of their finer-graph length, at most
    ``count`` paths accepted (the caller stops earlier when it has enough). A path's
    identity is its link sequence: the spur step removes link-level nodes and edges, so two
    paths that differ only in where they cross the same links count once.
    """
    n = fine.n
    all_edges = np.ones(len(fine.w), dtype=bool)
    dist, pred = fine.shortest(fine.s, all_edges)
    if not math.isfinite(dist[fine.t]):
        return
    first = _path_to(pred, fine.s, fine.t)
    accepted: list[list[int]] = []  # product paths
    # (length, tie, link sequence, product path, index where it left its parent)
    heap: list[tuple[float, int, tuple[int, ...], list[int], int]] = []
    pushed: set[tuple[int, ...]] = set()
    tie = 0

    def links_of(path: list[int]) -> tuple[int, ...]:
        return tuple(fine.link_of(v) for v in path)

    def simple(lk: tuple[int, ...]) -> bool:
        return len(set(lk)) == len(lk)

    candidate, deviation = first, 0
    while len(accepted) < count:
        lk = links_of(candidate)
        accepted.append(candidate)
        if simple(lk):
            yield tuple(i for i in lk if i < n)
        # spur from every node of the newest path but T, from where it left its parent on
        # (Lawler's rule: the spurs before that were tried with the parent)
        acc_links = [links_of(p) for p in accepted]
        for i in range(deviation, len(candidate) - 1):
            root = candidate[: i + 1]
            root_links = lk[: i + 1]
            keep = all_edges.copy()
            # links of the root (except the spur node's) are used up: simple paths
            gone = np.zeros(n + 2, dtype=bool)
            gone[list(root_links[:-1])] = True
            keep &= ~(gone[fine.lu] | gone[fine.lv])
            spur_link = root_links[-1]
            for p in acc_links:
                if len(p) > i + 1 and p[: i + 1] == root_links:
                    nxt = p[i + 1]
                    keep &= ~(((fine.lu == spur_link) & (fine.lv == nxt))
                              | ((fine.lu == nxt) & (fine.lv == spur_link)))
            d, pr = fine.shortest(root[-1], keep)
            if not math.isfinite(d[fine.t]):
                continue
            spur = _path_to(pr, root[-1], fine.t)
            path = root[:-1] + spur
            key = links_of(path)
            if key in pushed or not simple(key):
                continue
            pushed.add(key)
            tie += 1
            heapq.heappush(heap, (_sequence_length(fine.points, path), tie, key, path, i))
        if not heap:
            return
        candidate, deviation = heapq.heappop(heap)[3:]
