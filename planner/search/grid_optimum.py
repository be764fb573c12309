"""The exact best path a lambda grid can hold, and the gap decomposition built on it.

The colony (``planner/colony/colony.py``) walks a layered graph: layer 0 = {S}, layer ``i`` = the
grid points of link ``l_i``, layer ``n + 1`` = {T}, every point of a layer joined to every point of
the next. The shortest S -> T path through that graph is the best tour any colony on this grid can
find. It is a dynamic programme over the layers, O(n G^2) time and O(n G) memory (the distances of
one layer pair at a time), well under a millisecond on the shipped scenes.

This is a yardstick for the user and the benchmarks only: the colony never reads it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.geometry import as_portals, frozen, path_length

__all__ = ["GridOptimum", "grid_optimum", "gap_decomposition"]


@dataclass(frozen=True)
class GridOptimum:
    """The shortest path through the grid points of the links (read-only arrays).

    Attributes:
        length: its length (exactly ``path_length(path)``).
        path: ``(n + 2, 2)`` points, S first and T last.
        lambdas: ``(n,)`` the grid value chosen on each link.
        indices: ``(n,)`` the grid index chosen on each link (lowest index on ties).
    """

    length: float
    path: np.ndarray
    lambdas: np.ndarray
    indices: np.ndarray


def grid_optimum(start: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray,
                 portals: np.ndarray, grid: np.ndarray) -> GridOptimum:
    """Shortest S -> Q_1 -> ... -> Q_n -> T with every lambda_i taken from the grid.

    Args:
        start, target: shape ``(2,)``.
        portals: ``(n, 2, 2)``, link ``i`` from end A (lambda 0) to end B (lambda 1).
        grid: ``(G,)`` the same lambdas on every link, or ``(n, G)`` one row per link.

    Raises:
        ValueError: for a malformed ``portals`` or ``grid`` (wrong shape, empty, non-finite).
    """
    s = np.asarray(start, dtype=float).reshape(2)
    t = np.asarray(target, dtype=float).reshape(2)
    portals = as_portals(portals)
    n = len(portals)
    grid = np.asarray(grid, dtype=float)
    if grid.ndim == 1:
        grid = np.broadcast_to(grid, (n, grid.size))
    if grid.ndim != 2 or grid.shape[0] != n or (n and grid.shape[1] == 0):
        raise ValueError(f"grid must have shape (G,) or ({n}, G), got {grid.shape}")
    if not np.all(np.isfinite(grid)):
        raise ValueError("grid values must be finite")
    a, b = portals[:, 0], portals[:, 1]
    pts = a[:, None, :] + (b - a)[:, None, :] * grid[:, :, None]  # (n, G, 2)
    # forward pass: cost[j] = shortest S -> point j of the current layer; back[i][j] = the
    # point of layer i - 1 on that path
    prev = s[None, :]
    cost = np.zeros(1)
    back = []
    for layer in pts:
        d = np.hypot(*(layer[None, :, :] - prev[:, None, :]).transpose(2, 0, 1))
        total = cost[:, None] + d
        arg = total.argmin(axis=0)
        back.append(arg)
        cost = total[arg, np.arange(len(layer))]
        prev = layer
    final = cost + np.hypot(*(t[None, :] - prev).T)
    idx = np.zeros(n, dtype=np.intp)
    j = int(final.argmin())
    for i in range(n - 1, -1, -1):
        idx[i] = j
        j = int(back[i][j])
    rows = np.arange(n)
    path = np.vstack([s[None, :], pts[rows, idx], t[None, :]])
    return GridOptimum(length=path_length(path), path=frozen(path),
                       lambdas=frozen(grid[rows, idx]), indices=frozen(idx))


def _pct(a: float | None, b: float | None) -> float | None:
    """``100 (a / b - 1)``, None when undefined (missing value or b = 0 with a != b)."""
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
        return None
    if b == 0.0:
        return 0.0 if a == 0.0 else None
    return 100.0 * (a / b - 1.0)


def gap_decomposition(dijkstra: float, grid: float, corridor: float, global_: float,
                      colony: float | None = None,
                      best_corridor: float | None = None) -> dict[str, Any]:
    """Where the distance from the Dijkstra path to the global optimum goes (all in %).

    * ``dijkstra_to_grid``: what the colony's grid can gain over the Dijkstra path;
    * ``grid_to_corridor``: what the grid costs (any points on the same links are better);
    * ``corridor_to_global``: what the link lines cost (any path among the obstacles);
    * ``dijkstra_to_global``: all of it;
    * ``colony_to_grid``: how far the colony ended above the best path of its own grid
      (only with a colony result);
    * ``corridor_to_best_corridor`` and ``best_corridor_to_global`` (only with
      ``best_corridor``, the best corridor optimum of the corridors tried, planner/corridors):
      ``corridor_to_global`` split at it.

    Each gap is ``100 (longer / shorter - 1)`` with the longer one first, so they chain
    multiplicatively: ``(1 + d_dg)(1 + d_gc)(1 + d_cG) = 1 + d_dG`` (as fractions).
    """
    out = {
        "dijkstra_to_grid": _pct(dijkstra, grid),
        "grid_to_corridor": _pct(grid, corridor),
        "corridor_to_global": _pct(corridor, global_),
        "dijkstra_to_global": _pct(dijkstra, global_),
    }
    if colony is not None:
        out["colony_to_grid"] = _pct(colony, grid)
    if best_corridor is not None:
        out["corridor_to_best_corridor"] = _pct(corridor, best_corridor)
        out["best_corridor_to_global"] = _pct(best_corridor, global_)
    return out
