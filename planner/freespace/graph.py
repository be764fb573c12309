"""The midpoint graph: link midpoints V1..Vn, plus S and T attached to their cells' links."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.freespace.build import FreeSpace


def link_name(k: int) -> str:
    """The name of 0-based link line ``k`` in the papers' numbering: ``"V1"`` for link 0.

    The midpoint graph's node names, the viewer's labels and its route list all read it.
    """
    return f"V{k + 1}"


@dataclass(frozen=True)
class MidpointGraph:
    """Nodes V1..Vn (link midpoints, in link order), then S (index n) and T (index n + 1).

    ``edges`` are undirected node-index pairs with Euclidean ``weights`` (formula 2);
    ``adjacency[i]`` lists (neighbour, weight) pairs.
    """

    names: tuple[str, ...]
    points: np.ndarray
    edges: tuple[tuple[int, int], ...]
    weights: tuple[float, ...]
    adjacency: tuple[tuple[tuple[int, float], ...], ...]

    @property
    def source(self) -> int:
        """Index of S."""
        return len(self.names) - 2

    @property
    def sink(self) -> int:
        """Index of T."""
        return len(self.names) - 1

    def index(self, name: str) -> int:
        """Node index of a name such as ``"V8"``, ``"S"`` or ``"T"``."""
        return self.names.index(name)


def attach_endpoints(fs: FreeSpace, start: Sequence[float], target: Sequence[float]
                     ) -> MidpointGraph:
    """The midpoint graph with S and T joined to the links of the cells that hold them.

    Only S and T are attached here; the link lines and their adjacency come from ``fs``
    unchanged, so dragging S or T costs a cell lookup, not a rebuild.
    """
    n = len(fs.links)
    s_idx, t_idx = n, n + 1
    points = np.vstack([fs.midpoints.reshape(-1, 2), [start], [target]]).astype(float)
    points.setflags(write=False)
    edges = list(fs.link_edges)
    s_cells = fs.cells_at(start)
    t_cells = fs.cells_at(target)
    s_links = sorted({k for c in s_cells for k in fs.cell_links[c]})
    t_links = sorted({k for c in t_cells for k in fs.cell_links[c]})
    edges += [(k, s_idx) for k in s_links]
    edges += [(k, t_idx) for k in t_links]
    if set(s_cells) & set(t_cells):
        edges.append((s_idx, t_idx))
    edges = sorted(set(edges))
    e = np.array(edges, dtype=int).reshape(-1, 2)
    w = np.hypot(*(points[e[:, 0]] - points[e[:, 1]]).T) if len(e) else np.zeros(0)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n + 2)]
    for (i, j), d in zip(edges, w.tolist()):
        adj[i].append((j, d))
        adj[j].append((i, d))
    names = tuple(link_name(k) for k in range(n)) + ("S", "T")
    return MidpointGraph(names=names, points=points, edges=tuple(edges),
                         weights=tuple(w.tolist()), adjacency=tuple(tuple(a) for a in adj))
