"""The layered graph the ants walk: lambda grids, layer points, distances, heuristic.

Formulas 3 (points on the link lines), 5 and 8-11 (the heuristic eta^beta gamma^epsilon), as
pure functions of plain arrays, and :class:`Layers`, what they give for one grid (rebuilt when
refine re-centres the grids). The array layout is the colony's (planner/colony/colony.py):
``grid (n, G)``, layer points ``X (n + 2, G, 2)``, distances ``D (n + 1, G, G)``, a tour as its
``n + 1`` flat edge ids ``k G^2 + i G + j``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.colony import constants
from planner.colony.params import ColonyParams
from planner.geometry import obstacle_distance_for
from planner.scene.errors import SceneError

__all__ = [
    "PAPER_GRID",
    "ColonyTooLarge",
    "Layers",
    "build_layers",
    "check_colony_size",
    "edge_ids",
    "grid_lambdas",
    "heuristic",
    "initial_path_edges",
    "layer_distances",
    "layer_points",
    "tour_indices",
]

PAPER_GRID: np.ndarray = np.round(np.arange(1, 11) / 10.0, 12)
"""The paper grid {0.1, 0.2, ..., 1.0} of the classic teaching code (lambda 0 excluded)."""


class ColonyTooLarge(SceneError):
    """The layered graph of this route and grid would exceed :data:`MAX_EDGES` (bad input)."""


def check_colony_size(n_links: int, G: int) -> None:
    """Raise :class:`ColonyTooLarge` if ``n_links`` links with ``G`` grid points are too many."""
    edges = (n_links + 1) * G * G
    limit = constants.MAX_EDGES
    if edges > limit:
        most = math.isqrt(limit // (n_links + 1))
        raise ColonyTooLarge(
            f"a grid of {G} points on a route across {n_links} link lines has {edges:,} edges, "
            f"above the colony's limit of {limit:,} (about 1.2 GB): use --grid {most} or "
            f"less here, or --refine to reach the continuous optimum with a small grid")


def grid_lambdas(grid: int | str) -> np.ndarray:
    """The lambda grid: ``N`` evenly spaced values in [0, 1], or the paper grid for ``"paper"``."""
    if grid == "paper":
        return PAPER_GRID.copy()
    return np.linspace(0.0, 1.0, int(grid))


def layer_points(start: np.ndarray, target: np.ndarray, portals: np.ndarray,
                 grid: np.ndarray) -> np.ndarray:
    """Layer points ``X (n + 2, G, 2)`` (formula 3, Q = A + (B - A) lambda): S repeated, the
    grid points of each link, T repeated."""
    n, G = grid.shape
    a = portals[:, 0, :]
    b = portals[:, 1, :]
    pts = a[:, None, :] + (b - a)[:, None, :] * grid[:, :, None]  # (n, G, 2)
    X = np.empty((n + 2, G, 2))
    X[0] = start
    X[1:-1] = pts
    X[-1] = target
    return X


def layer_distances(X: np.ndarray) -> np.ndarray:
    """Distances ``D (n + 1, G, G)``: ``D[k, i, j]`` from point i of layer k to point j of k + 1."""
    diff = X[1:, None, :, :] - X[:-1, :, None, :]  # (n+1, G, G, 2)
    return np.sqrt((diff**2).sum(axis=-1))


def edge_ids(idx: np.ndarray, G: int) -> np.ndarray:
    """Edge ids ``(n + 1,)`` of the tour through layer points ``idx`` ``(n + 2,)``."""
    return np.arange(len(idx) - 1) * (G * G) + idx[:-1] * G + idx[1:]


def tour_indices(E: np.ndarray, G: int) -> np.ndarray:
    """Layer indices ``(k, n + 2)`` of the tours whose edge ids are the columns of E."""
    idx = np.zeros((E.shape[1], E.shape[0] + 1), dtype=np.intp)
    idx[:, 1:-1] = E[:-1].T % G  # column j of block k = point of layer k + 1
    return idx


def initial_path_edges(grid: np.ndarray) -> np.ndarray:
    """Edge ids (n + 1,) of the tour through the grid points nearest lambda = 0.5."""
    n, G = grid.shape
    mid = np.zeros(n + 2, dtype=np.intp)
    mid[1:-1] = np.abs(grid - 0.5).argmin(axis=1)
    return np.arange(n + 1) * G * G + mid[:-1] * G + mid[1:]


def heuristic(params: ColonyParams, D: np.ndarray, X: np.ndarray, dT: np.ndarray,
              dob: np.ndarray, d_st: float, refines: int,
              best_path: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(eta^beta (n, G, G), gamma^epsilon (n, G), H (n G, G))`` for the n choice blocks,
    ``H = max(eta^beta * gamma^epsilon, H_MIN)`` (formulas 5 and 8-11).

    ``dT``: straight distances of the grid points to T; ``dob``: their obstacle distances
    (NaN without obstacles: gamma = 1); ``refines``: refines done so far (after the first the
    distance to go is estimated along ``best_path``, the incumbent, and gamma is dropped)."""
    p = params
    n, G = dT.shape
    D = D[:n]
    if p.variant == "classic":
        eta = 1.0 / np.maximum(D, constants.DIST_REG * d_st)
        eta_beta = eta**p.beta
        return eta_beta, np.ones((n, G)), np.maximum(eta_beta, constants.H_MIN).reshape(n * G, G)
    # improved: A*-style eta (formula 9) with mu = 1 + (mu0 - 1) d_jT / d_ST
    if refines and constants.REFINE_LOOKAHEAD:
        # refined windows: the distance to go is estimated along the incumbent, from j
        # to the incumbent's next point and on to T (the straight d_jT cuts obstacles)
        bp = best_path
        seg = np.sqrt(((bp[1:] - bp[:-1]) ** 2).sum(axis=1))
        rest = np.concatenate((np.cumsum(seg[::-1])[::-1], [0.0]))  # from layer l to T
        nxt = bp[2:]  # (n, 2): next incumbent point after link k
        pts = X[1:-1]
        dT = np.sqrt(((pts - nxt[:, None, :]) ** 2).sum(axis=-1)) + rest[2:, None]
    mu = np.maximum(1.0 + (p.mu0 - 1.0) * dT / d_st, 1.0)  # (n, G)
    n_next = np.full((n, 1), float(G))
    if n:
        n_next[-1] = 1.0  # from the last link the only next node is T
    f = D + (mu * dT + 1.0 / n_next)[:, None, :]
    gamma = 1.0 / (dob + constants.OBSTACLE_REG * d_st)  # (n, G), formula 11
    gamma[np.isnan(gamma)] = 1.0
    # the obstacle factor is used "at the beginning of searching": on the full-link grid
    # only; once refine has narrowed the windows it is dropped (docs/algorithm.md)
    eps = 0.0 if (refines and constants.GAMMA_FIRST_STAGE_ONLY) else p.epsilon
    eta_beta = (1.0 / f) ** p.beta
    gamma_eps = gamma**eps
    H = eta_beta * gamma_eps[:, None, :]
    return eta_beta, gamma_eps, np.maximum(H, constants.H_MIN).reshape(n * G, G)


@dataclass(eq=False)
class Layers:
    """The layered graph of one grid: what the ants' choices and the tour lengths read.

    Attributes:
        grid: ``(n, G)`` the candidate lambdas of each link.
        X: ``(n + 2, G, 2)`` layer points; D: ``(n + 1, G, G)`` distances (``Dflat`` a flat
            view, indexed by edge id).
        dT: ``(n, G)`` straight distance of each grid point to T.
        obstacle_distance: ``(n, G)`` d(j, b) of each grid point (formula 11; NaN without
            obstacles, zeros once refine has dropped the obstacle factor).
        eta_beta, gamma_eps, H: the heuristic (:func:`heuristic`), set by
            :meth:`set_heuristic` (again when beta, mu0 or epsilon change).
    """

    grid: np.ndarray
    X: np.ndarray
    D: np.ndarray
    Dflat: np.ndarray
    dT: np.ndarray
    obstacle_distance: np.ndarray
    eta_beta: np.ndarray
    gamma_eps: np.ndarray
    H: np.ndarray

    def set_heuristic(self, params: ColonyParams, d_st: float, refines: int,
                      best_path: np.ndarray) -> None:
        """Recompute eta^beta, gamma^epsilon and H for the current parameters."""
        self.eta_beta, self.gamma_eps, self.H = heuristic(
            params, self.D, self.X, self.dT, self.obstacle_distance, d_st, refines, best_path)


def build_layers(start: np.ndarray, target: np.ndarray, portals: np.ndarray, grid: np.ndarray,
                 obstacles: tuple[Any, ...], params: ColonyParams, d_st: float, refines: int,
                 best_path: np.ndarray) -> Layers:
    """Points, distances, heuristic inputs and heuristic for ``grid`` (once per grid)."""
    n, G = grid.shape
    X = layer_points(start, target, portals, grid)
    D = layer_distances(X)
    pts = X[1:-1]
    # target-side quantities of the n choice blocks (block p lands on layer p+1 = link p)
    dT = np.sqrt(((pts - target) ** 2).sum(axis=-1))  # (n, G)
    if refines and constants.GAMMA_FIRST_STAGE_ONLY:
        dob = np.zeros((n, G))  # unused: the obstacle factor is off after refining
    elif obstacles and n:
        dob = obstacle_distance_for(obstacles)(pts.reshape(-1, 2)).reshape(n, G)
    else:
        dob = np.full((n, G), np.nan)  # no obstacles: gamma = 1
    eta_beta, gamma_eps, H = heuristic(params, D, X, dT, dob, d_st, refines, best_path)
    return Layers(grid, X, D, D.reshape(-1), dT, dob, eta_beta, gamma_eps, H)
