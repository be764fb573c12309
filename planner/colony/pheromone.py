"""The pheromone: its state and the update phase (formulas 6-7, 14-15, and our MMAS limits).

:class:`Pheromone` holds ``tau (n + 1, G, G)`` with its flat and choice-row views and the MAX-MIN
limits; :func:`update_improved` and :func:`update_classic` are the pheromone phase of one
iteration of the numpy reference (the compiled loop, planner/colony/_kernel.c, does the same
operations in the same order). See docs/algorithm.md, formulas 6, 7, 14, 15 and "MMAS".
"""

from __future__ import annotations

import numpy as np

from planner.colony import constants
from planner.colony.params import ColonyParams

__all__ = ["Pheromone", "best_tour_every", "mmas_ratio", "q0_next", "update_classic",
           "update_improved"]


class Pheromone:
    """The pheromone of one colony and its limits.

    Attributes:
        tau: ``(n + 1, G, G)``; ``flat`` a flat view (indexed by edge id), ``choice`` the n
            choice blocks as ``(n G, G)`` rows (views: ``tau`` is updated in place).
        tau_min: the lower limit of the last update; tau_max: MMAS's upper limit (max(tau0,
            the largest deposit so far)); dep_max: the largest deposit so far.
        p_dec: MMAS: the probability of the best edge per decision (the n-th root of
            ``MMAS_P_BEST``); avg1: the candidates per decision less one ((G + 1) / 2 - 1).
    """

    def __init__(self, n: int, G: int, m: int, tau0: float) -> None:
        self.tau = np.full((n + 1, G, G), tau0)
        self.flat = self.tau.reshape(-1)
        self.choice = self.tau[:n].reshape(n * G, G)
        self.tau_min = 0.0
        self.tau_max = tau0  # MMAS: max(tau0, the largest deposit so far)
        self.dep_max = 0.0
        # MMAS lower limit (ACOTSP, see mmas_ratio): p_x = the n-th root of p_best, the
        # probability of the best edge per decision; avg = (G + 1) / 2 candidates per decision
        self.p_dec = constants.MMAS_P_BEST ** (1.0 / max(n, 1))
        self.avg1 = (G + 1) / 2.0 - 1.0 if G > 1 else 1.0
        self._counts = np.arange(m * (n + 1) + 1, dtype=float)  # ants on one edge: 0 .. m(n+1)
        self._keep_key = (-1.0, -1.0)
        self._keep = self._counts

    def keep(self, local_rate: float, rho: float) -> np.ndarray:
        """``(1 - rho) (1 - local_rate)^c`` per count c of ants on an edge: the local update
        (formula 14, c times) fused with the evaporation of formula 15 (remade when the
        two rates change)."""
        if self._keep_key != (local_rate, rho):
            self._keep = (1.0 - rho) * (1.0 - local_rate) ** self._counts
            self._keep_key = (local_rate, rho)
        return self._keep

    def fill(self, value: float) -> None:
        """Every edge to ``value`` (a restart or a refine)."""
        self.tau.fill(value)


def q0_next(params: ColonyParams, it: int) -> float:
    """q0 of the iteration after ``it`` (formula 13), at least 0."""
    p = params
    return max(0.0, p.delta * (p.iterations - it - 1) / p.iterations)


def mmas_ratio(trail: Pheromone, q0: float, alpha: float) -> float:
    """tau_min / tau_max such that an ant builds the best tour with probability p_best
    when the pheromone has converged (ACOTSP's rule, extended to formula 12: a greedy
    choice, probability q0, always takes the best tour's edge)."""
    x = trail.p_dec
    if x <= q0:
        return 1.0
    x = (x - q0) / (1.0 - q0)
    r = (1.0 - x) / (x * trail.avg1)
    return min(1.0, r ** (1.0 / alpha)) if alpha > 0 else 1.0


def best_tour_every(age: int) -> int:
    """ACOTSP's schedule (MMAS with local search): every how many iterations the deposit
    goes to the best tour since the last restart instead of the iteration best; ``age`` is
    the iterations done since the last restart, before this one."""
    for limit, every in ((25, 25), (75, 5), (125, 3), (250, 2)):
        if age < limit:
            return every
    return 1


def update_improved(trail: Pheromone, params: ColonyParams, it: int, cnt: np.ndarray,
                    sel: np.ndarray, ls: float, lb: float, best_length: float,
                    deposit_on: tuple[np.ndarray, float] | None) -> None:
    """Formulas 14 and 15 (and, ours, the MMAS limits) of iteration ``it``.

    ``cnt``: ants per edge; ``sel``, ``ls``: the selected tour (the locally searched
    iteration best) and its length; ``lb``: the iteration's worst length; ``best_length``:
    the best so far, this iteration included; ``deposit_on``: the tour and length that get
    the deposit instead of ``sel`` (MMAS's schedule: the best since the last restart), or None.
    """
    p = params
    flat = trail.flat
    rho = p.rho
    tau0 = p.tau0
    # local update (formula 14) in lockstep: an edge crossed by c ants, c times, fused
    # with the evaporation of formula 15: tau <- (1 - rho) (tau0 + (tau - tau0) (1 - lambda)^c)
    keep = trail.keep(p.local_rate, rho)
    np.subtract(flat, tau0, flat)
    np.multiply(flat, keep.take(cnt), flat)
    np.add(flat, (1.0 - rho) * tau0, flat)
    # global update (formula 15) on the selected tour: the (locally searched) iteration
    # best, or with mmas (ours) on ACOTSP's schedule the best tour since the last restart
    lG = best_length
    lk = ls
    if deposit_on is not None:
        sel, lk = deposit_on
    factor = (ls - lG) / lG if lG > 0.0 else 0.0
    mode = p.global_update
    if mode == "floor":
        factor = max(factor, p.global_floor)
    deposit = (p.q / lk) * factor * (ls + lb) / 2.0 if lk > 0.0 else 0.0
    if factor == 0.0 and mode == "classic" and lk > 0.0:
        deposit = p.q / lk
    flat[sel] += rho * deposit  # n + 1 distinct edges (no ufunc.at needed)
    if p.mmas == "on":
        # tau_max = max(tau0, the largest deposit so far): no update lifts an edge above
        # it (a convex mix of tau and tau0, times 1 - rho, plus rho times a deposit), so
        # only the lower limit needs enforcing
        if deposit > trail.dep_max:
            trail.dep_max = deposit
        trail.tau_max = max(tau0, trail.dep_max)
        tau_min = trail.tau_max * mmas_ratio(trail, q0_next(p, it), p.alpha)
    else:
        tau_min = constants.TAU_MIN_REL * tau0
    np.maximum(flat, tau_min, out=flat)
    trail.tau_min = tau_min


def update_classic(trail: Pheromone, params: ColonyParams, E_flat: np.ndarray,
                   lengths: np.ndarray) -> None:
    """Formulas 6-7: every ant deposits Q / L_k on its tour (edge ids ``E_flat``, block by
    block)."""
    p = params
    flat = trail.flat
    blocks = len(E_flat) // max(len(lengths), 1)
    inv = np.divide(p.q, lengths, out=np.zeros(len(lengths)), where=lengths > 0.0)
    dep = np.bincount(E_flat, weights=np.tile(inv, blocks), minlength=flat.size)
    flat *= 1.0 - p.rho
    flat += p.rho * dep
    trail.tau_min = constants.TAU_MIN_REL * p.tau0
    np.maximum(flat, trail.tau_min, out=flat)
