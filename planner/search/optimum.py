"""The value of an exact reference for the colony: :class:`Optimum`.

Made by ``planner.search.funnel`` (the corridor optimum) and ``planner.search.visibility`` (the
global optimum); a module of its own so that both import it and neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Optimum:
    """An exact shortest path: its ``length``, its ``path`` points and, for a corridor, the
    ``lambdas`` where it crosses each link line (0 at end A, 1 at end B)."""

    length: float
    path: np.ndarray
    lambdas: np.ndarray | None = None
