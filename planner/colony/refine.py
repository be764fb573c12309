"""Refine (``--refine``, ours): re-centre each link's grid on the best lambdas so far.

A trust region per link: :class:`RefineWindows` holds the window half-widths and when the last
refine happened; :func:`refine_grid` computes the new grids (a pure function). The colony then
rebuilds its layered graph and resets the pheromone. See docs/algorithm.md, "Refine".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.colony import constants

__all__ = ["RefineWindows", "refine_grid"]


@dataclass(eq=False)
class RefineWindows:
    """The refine state of a colony over ``n`` links.

    Attributes:
        half: ``(n,)`` window half-widths (0.5: the whole link).
        reference: the best length at the last refine (did the best improve since?).
        refines: refines done so far; last_refine: the iteration of the last one (0: none).
    """

    n: int
    reference: float = np.inf
    refines: int = 0
    last_refine: int = 0
    half: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.half = np.full(self.n, 0.5)

    def due(self, it: int, best_iteration: int) -> bool:
        """Refine after iteration ``it``: the best is REFINE_PATIENCE iterations old and so is
        the last refine (the caller checks that refine is on and iterations remain)."""
        patience = constants.REFINE_PATIENCE
        return it - best_iteration >= patience and it - self.last_refine >= patience


def refine_grid(grid: np.ndarray, half: np.ndarray, best_lambdas: np.ndarray,
                best_points: np.ndarray, stalled: bool) -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray]:
    """The re-centred grids: ``(grid (n, G), half (n,), near (n,))``, ``near`` the index of
    each link's best lambda on its new grid.

    A link whose best lambda (``best_lambdas``, at grid index ``best_points``) sits on an
    inner edge of its window gets a wider window (x 1 / REFINE_SHRINK, at most the whole link);
    otherwise the window shrinks by REFINE_SHRINK only if the best length ``stalled`` since
    the last refine. The best so far stays on the grid, exactly.
    """
    G = grid.shape[1]
    best = best_lambdas
    at_lo = (best_points == 0) & (grid[:, 0] > 0.0)
    at_hi = (best_points == G - 1) & (grid[:, -1] < 1.0)
    edge = at_lo | at_hi
    shrink = constants.REFINE_SHRINK
    grow = np.minimum(half / shrink, 0.5)
    half = np.where(edge, grow, half * shrink if stalled else half)
    lo = np.maximum(best - half, 0.0)
    hi = np.minimum(best + half, 1.0)
    new = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, G)[None, :]
    near = np.abs(new - best[:, None]).argmin(axis=1)
    rows = np.arange(len(new))
    new[rows, near] = best  # the best so far stays on the grid, exactly
    return new, half, near
