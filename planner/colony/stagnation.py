"""Statistics and search control: the stagnation measure and the restart rule (ours).

:func:`tour_stagnation` is the measure from the ants' points; :class:`Stagnation` computes the
same value from a colony's edge counts, every iteration. :class:`SearchControl` is the restart
state (restarts, the best tour since the last restart, which MMAS's schedule deposits on) and
:func:`stagnated` the rule (after ACOTSP). See docs/algorithm.md, "Stagnation and restarts".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.colony import constants

__all__ = ["SearchControl", "Stagnation", "max_entropy", "stagnated", "tour_stagnation"]


def max_entropy(m: int, g: int) -> float:
    """The largest entropy m ants can have on g points (counts as equal as possible)."""
    if m <= 1 or g <= 1:
        return 0.0
    q, r = divmod(m, g)
    clogc = 0.0
    for c, k in ((q + 1, r), (q, g - r)):
        if c > 1:
            clogc += k * c * math.log(c)
    return math.log(m) - clogc / m


def tour_stagnation(points: np.ndarray, grid_size: int) -> float:
    """Stagnation of one iteration: ``1 - H / H_max``, from the ants' tours.

    ``points`` is ``(m, n)``, the grid index each ant chose on each link. The tours are
    n + 1 decisions: the edge S -> link 1, the n - 1 edges between links, link n -> T. ``H``
    is the sum over the decisions of the entropy of the ants' distribution over that
    decision's edges (G, G^2, ..., G^2, G of them), and ``H_max`` the largest sum m ants can
    reach. 0: the ants are spread as evenly as they can be; 1: every ant walked the same
    tour (also for m = 1 or no links). The colony computes the same value from its edge
    counts.
    """
    points = np.asarray(points)
    m, n = points.shape
    if n == 0:
        return 1.0
    h_max = 2 * max_entropy(m, grid_size) + (n - 1) * max_entropy(m, grid_size**2)
    if h_max <= 0.0:
        return 1.0
    decisions = [points[:, 0]] + [points[:, k] * grid_size + points[:, k + 1]
                                  for k in range(n - 1)] + [points[:, -1]]
    h = 0.0
    for d in decisions:
        c = np.unique(d, return_counts=True)[1] / m
        h -= float((c * np.log(c)).sum())
    return min(1.0, max(0.0, 1.0 - h / h_max))


class Stagnation:
    """The stagnation measure of m ants on n links of G points, from edge counts.

    Attributes (also the compiled loop's): ``clogc`` ``(m + 1,)`` c log c per possible count
    of ants on one edge; ``h_max`` the largest total entropy; ``h_log`` = (n + 1) log m.
    """

    def __init__(self, n: int, G: int, m: int) -> None:
        self.m = m
        counts = np.arange(m * (n + 1) + 1, dtype=float)
        # tour entropy (tour_stagnation): c log c per possible count of ants on one point
        self.clogc = np.zeros(m + 1)
        self.clogc[2:] = counts[2 : m + 1] * np.log(counts[2 : m + 1])
        # the largest total entropy: m ants spread over the G edges out of S, the G^2 edges
        # of each inner block and the G edges into T (sum over the n + 1 blocks)
        self.h_max = (max_entropy(m, G) * (2 if n else 1)
                      + max(n - 1, 0) * max_entropy(m, G * G)) if n else 0.0
        self.h_log = (n + 1) * math.log(m) if m > 0 else 0.0

    def measure(self, cnt: np.ndarray) -> float:
        """One minus the normalised tour entropy of an iteration (see tour_stagnation);
        ``cnt``: ants per edge."""
        if self.h_max <= 0.0:
            return 1.0
        # sum over the edges of c log c, c = ants on the edge; per block the entropy is
        # log m - (sum c log c) / m
        h = self.h_log - float(self.clogc.take(cnt).sum()) / self.m
        return min(1.0, max(0.0, 1.0 - h / self.h_max))


@dataclass(eq=False)
class SearchControl:
    """The restart state of a colony (the improved variant's stagnation response).

    Attributes:
        restarts: pheromone re-initialisations so far; restarted: one after this iteration.
        last_restart: the iteration of the last re-initialisation (0: none).
        rb_length, rb_edges, rb_iteration: the best tour since the last restart (its length
            as summed from D, its edge ids, the iteration it was found).
    """

    n: int
    restarts: int = 0
    restarted: bool = False
    last_restart: int = 0
    rb_length: float = np.inf
    rb_iteration: int = 0
    rb_edges: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.rb_edges = np.zeros(self.n + 1, dtype=np.intp)

    def offer(self, it: int, edges: np.ndarray, length: float) -> None:
        """The tour of iteration ``it`` becomes the best since the last restart if shorter."""
        if length < self.rb_length:
            self.rb_length = length
            self.rb_edges = edges.copy()
            self.rb_iteration = it

    def restart(self, it: int) -> None:
        """Count a re-initialisation after iteration ``it`` (the pheromone is the caller's)."""
        self.rb_length = np.inf
        self.restarts += 1
        self.restarted = True
        self.last_restart = it


def stagnated(control: SearchControl, it: int, stagnation: float, best_iteration: int) -> bool:
    """The restart rule (ours, after ACOTSP): stagnated by the measure (>=
    RESTART_STAGNATION) with no new best for RESTART_PATIENCE iterations, or no better
    tour since the last restart for RESTART_IDLE iterations."""
    idle = it - max(control.rb_iteration, control.last_restart)
    if idle >= constants.RESTART_IDLE:
        return True
    return (stagnation >= constants.RESTART_STAGNATION
            and it - max(best_iteration, control.last_restart) >= constants.RESTART_PATIENCE)
