"""Ant colony refinement over the link lines of a route (method.md section 3).

The route crosses link lines (portals) ``l_1 .. l_n``; a point on ``l_i`` is
``Q_i(lambda_i) = A_i + (B_i - A_i) * lambda_i`` (formula 3). ``lambda`` is sampled on a grid of
``G`` values per link, and the ants walk a layered graph: layer 0 = {S}, layer ``i`` = the grid
points of ``l_i``, layer ``n + 1`` = {T}. Pheromone and heuristic live on the edges between
consecutive layers.

Array layout (documented contract, used by the viewer):

* ``grid_values``: ``(n, G)``, the candidate lambdas of each link (rows differ after refining).
* Layer points ``X``: ``(n + 2, G, 2)``; layer 0 is S repeated ``G`` times and layer ``n + 1``
  is T repeated ``G`` times, so every layer pair is a ``G x G`` block.
* ``pheromone``: ``(n + 1, G, G)``; ``pheromone[p, i, j]`` is the edge from point ``i`` of layer
  ``p`` to point ``j`` of layer ``p + 1``. Only row 0 of block 0 (ants start at S) and column 0
  of block ``n`` (every ant ends at T) are ever used; the other entries of those two blocks are
  carried along untouched by choice and may be ignored.
* Internally a tour is its ``n + 1`` flat edge ids ``k G^2 + i G + j`` (an ``(n + 1, m)``
  array for the colony); lengths, local update and deposits all work on these ids.

One iteration runs ACOTSP's phases in order (``Colony._iterate``, the numpy reference):
construct (every ant's walk, construct.py), local search (ours, on the iteration best,
local_search.py), statistics (lengths, best so far), pheromone update (formulas 14-15, or 6-7
for classic, with the MMAS limits of ours, pheromone.py), search control (stagnation measure,
restart, refine: stagnation.py, refine.py). The compiled loop (kernel.py, _kernel.c) runs the
same phases, bit for bit. The improved variant's additions (``--mmas``, ``--restart``,
``--local-search``, all on by default) are ours; switched off they give the paper's dynamics.

In the reference all ants of an iteration are computed together: there is no Python loop over
ants. The only Python loop inside an iteration is over the ``n`` layers (construct.py). The
local search of one tour descends on Python lists for short routes (numpy calls on a few
numbers cost more than the arithmetic), with numpy for long ones.

See ``docs/algorithm.md`` for the formula-to-code map and every interpretation made.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from planner.colony import constants
from planner.colony.graph import (
    tour_indices,
)
from planner.colony.kernel import KERNELS, KernelBuffers, compiled, default_kernel, run_compiled
from planner.colony.params import ColonyParams
from planner.colony.pheromone import best_tour_every, update_classic, update_improved
from planner.colony.refine import refine_grid
from planner.colony.snapshot import ColonySnapshot, LastIteration, make_snapshot
from planner.colony.stagnation import stagnated
from planner.colony.state import ColonyProblem, ColonyState, layers_for, new_state
from planner.geometry import as_portals

__all__ = ["Colony", "run_colony", "colony_result"]


class Colony:
    """An ant colony refining a route through ``portals`` (classic or improved variant).

    Args:
        start, target: shape ``(2,)``.
        portals: ``(n, 2, 2)``; portal ``i`` runs from end A (lambda 0) to end B (lambda 1).
            ``n`` may be 0 (S and T in one cell: the path is S -> T).
        obstacles: shapely Polygons, for the improved variant's obstacle factor d(j, b).
        params: the colony parameters.
        kernel: ``"c"`` (the compiled loop) or ``"numpy"`` (the reference); both give the
            same run. Default: :func:`default_kernel`.

    ``step()`` advances one iteration and returns a :class:`ColonySnapshot`; ``run()`` goes to
    the end. ``set_params(**changes)`` changes parameters between steps (structural ones restart).
    """

    _state: ColonyState
    _snap: ColonySnapshot | None  # the latest snapshot, made when first asked for
    _kbuf: KernelBuffers | None  # the compiled loop's buffers, made when first needed

    def __init__(
        self,
        start: Sequence[float] | np.ndarray,
        target: Sequence[float] | np.ndarray,
        portals: np.ndarray,
        obstacles: Sequence[Any] = (),
        params: ColonyParams | None = None,
        kernel: str | None = None,
    ) -> None:
        kernel = default_kernel() if kernel is None else kernel
        if kernel not in KERNELS:
            raise ValueError(f"kernel {kernel!r}: one of {', '.join(KERNELS)}")
        if kernel == "c" and compiled is None:
            raise ValueError("kernel 'c': planner.colony._kernel is not built (reinstall antlink)")
        self._kernel = kernel
        start = np.asarray(start, dtype=float).reshape(2)
        target = np.asarray(target, dtype=float).reshape(2)
        portals = as_portals(portals)
        # d(j, b) through planner.geometry.obstacle_distance_for
        d_st = float(np.hypot(*(target - start))) or 1.0
        self._problem = ColonyProblem(start, target, portals, tuple(obstacles), d_st)
        self._params = params if params is not None else ColonyParams()
        self._restart()

    # ------------------------------------------------------------------ public API

    @property
    def params(self) -> ColonyParams:
        """The current parameters."""
        return self._params

    @property
    def done(self) -> bool:
        """True once the iteration budget Nc is spent."""
        return self._state.iteration >= self._params.iterations

    @property
    def snapshot(self) -> ColonySnapshot | None:
        """The latest snapshot (None before the first step)."""
        s = self._state
        if s.iteration == 0:
            return None
        if self._snap is None or self._snap.iteration != s.iteration:
            self._snap = make_snapshot(s.iteration, self.done, s.records, s.best, s.trail.tau,
                                       s.control.restarted, s.control.restarts)
        return self._snap

    @property
    def kernel(self) -> str:
        """The iteration loop this colony runs: ``"c"`` or ``"numpy"`` (the same runs)."""
        return self._kernel

    @property
    def n_links(self) -> int:
        """Number of link lines ``n`` the route crosses."""
        return self._problem.n

    @property
    def state(self) -> ColonyState:
        """The run state (planner/colony/state.py), for inspection: read it, do not change it."""
        return self._state

    def step(self) -> ColonySnapshot:
        """Advance one iteration and return its snapshot (no-op once done)."""
        if not self.done:
            self._advance(self._state.iteration + 1)
        snap = self.snapshot
        if snap is None:  # Nc == 0 cannot happen (params range), kept for type checkers
            raise RuntimeError("colony has no iterations")
        return snap

    def run_until(self, iteration: int) -> ColonySnapshot:
        """Run up to ``iteration`` (at most Nc, at least one step) and return its snapshot:
        the same run as stepping there, without a snapshot per iteration."""
        self._advance(min(max(iteration, self._state.iteration, 1), self._params.iterations))
        snap = self.snapshot
        assert snap is not None
        return snap

    def run(self) -> ColonySnapshot:
        """Run the remaining iterations and return the final snapshot."""
        self._advance(self._params.iterations)
        return self.step()

    def set_params(self, **changes: Any) -> bool:
        """Change parameters; returns True if the colony restarted.

        Structural parameters (variant, ants, iterations, grid, refine, seed) restart the
        colony from iteration 0. The others (alpha, beta, rho, q, tau0, local_rate, delta, mu0,
        epsilon, global_update, global_floor, restart, mmas, local_search) apply from the next
        iteration, keeping the pheromone and the best so far.

        Raises:
            ValueError: for an unknown name or an out-of-range value (nothing changes).
        """
        new = self._params.replace(**changes)
        restart = self._params.changed_structural(new)
        old = self._params
        self._params = new
        if restart:
            self._restart()
        elif (new.beta, new.mu0, new.epsilon) != (old.beta, old.mu0, old.epsilon):
            s = self._state
            s.layers.set_heuristic(new, self._problem.d_st, s.windows.refines, s.best.path)
        return restart

    def transition_terms(self, layer: int, point: int) -> dict[str, Any]:
        """The factors of the transition rule for one ant, as the next iteration will use them.

        ``layer`` is the link the ant chooses a point on (0 = the first link, whose previous
        layer is S), ``point`` the grid point it stands on in the previous layer (0 for S).
        Returns ``tau_alpha``, ``eta_beta``, ``gamma_epsilon`` and ``probability`` (the
        roulette-wheel probabilities, formula 4 or 10), one value per candidate point of link
        ``layer``, and ``q0``, the probability of the greedy choice (formula 12) in the next
        iteration. Classic variant: ``gamma_epsilon`` is all ones and ``q0`` is 0.

        Raises:
            ValueError: for a layer outside ``0 .. n - 1`` or a point outside the grid.
        """
        s = self._state
        n, G = self._problem.n, s.G
        if not 0 <= layer < n:
            raise ValueError(f"layer {layer}: the route has {n} link(s) (0 .. {n - 1})")
        hi = 0 if layer == 0 else G - 1
        if not 0 <= point <= hi:
            raise ValueError(f"point {point}: out of range 0 .. {hi} for layer {layer}")
        p = self._params
        tau_alpha = s.trail.tau[layer, point] ** p.alpha
        eta_beta = s.layers.eta_beta[layer, point].copy()
        gamma_eps = s.layers.gamma_eps[layer].copy()
        w = np.maximum(tau_alpha * eta_beta * gamma_eps, 0.0)
        total = w.sum()
        prob = w / total if total > 0 else np.full(G, 1.0 / G)
        it = s.iteration + 1
        q0 = 0.0
        if p.variant == "improved" and it <= p.iterations:
            q0 = max(0.0, p.delta * (p.iterations - it) / p.iterations)
        return {"tau_alpha": tau_alpha, "eta_beta": eta_beta, "gamma_epsilon": gamma_eps,
                "probability": prob, "q0": float(q0)}

    # ------------------------------------------------------------------ (re)start

    def _restart(self) -> None:
        """Back to iteration 0 with the current parameters (a new generator from the seed)."""
        self._state = new_state(self._problem, self._params)
        self._snap = None
        self._kbuf = None

    # ------------------------------------------------------------------ iterations

    def _advance(self, until: int) -> None:
        """Run iterations up to ``until`` (1-based, inclusive) with this colony's kernel."""
        s = self._state
        if self._kernel == "numpy" or self._problem.n == 0:
            while s.iteration < until:
                self._iterate()
            return
        while s.iteration < until:
            p = self._params
            if self._kbuf is None:
                self._kbuf = KernelBuffers(self._problem.n, s.G, p.ants, s.ants.nd,
                                           p.iterations, s.trail.flat.size)
            if run_compiled(s, p, self._kbuf, s.iteration + 1, until + 1):
                self._refine(s.iteration)

    def _iterate(self) -> None:
        """One iteration of the numpy reference, in ACOTSP's phases: construct, local search,
        statistics, pheromone update, search control (the compiled loop runs the same)."""
        s, p = self._state, self._params
        it = s.iteration + 1
        improved = s.ants.nd == 2
        q0 = p.delta * (p.iterations - it) / p.iterations if improved else 0.0
        self._construct(it, q0, improved)
        ib, iw, lg, lb = self._evaluate()
        sel, ls = self._local_search(ib, lg, improved)
        self._statistics(it, sel, ls, improved)
        cnt = np.bincount(s.ants.E_flat, None, s.trail.flat.size)  # ants per edge
        self._update_pheromone(it, cnt, sel, ls, lb, improved)
        self._record(it, cnt, ib, iw, lg, q0)
        self._search_control(it, improved)

    def _construct(self, it: int, q0: float, improved: bool) -> None:
        """Construct: every ant's walk (edge ids into ``ants.E``); ant 0 of iteration 1 walks
        the initial path."""
        s = self._state
        E = s.ants.E
        if self._problem.n:
            s.ants.construct(it, q0, improved, s.trail.choice, s.layers.H, s.rng, self._params)
        else:
            E[0] = 0  # S -> T
        if it == 1 and constants.INITIAL_PATH_ANT:
            # ant 0 of the first iteration walks the initial (Dijkstra) path: the grid points
            # nearest lambda = 0.5 (exactly the midpoints when the grid holds 0.5). Ants do
            # not interact within a walk (lockstep), so replacing its tour afterwards is the
            # same as steering it; its random draws are consumed and ignored.
            E[:, 0] = s.initial_edges

    def _evaluate(self) -> tuple[int, int, float, float]:
        """The ants' tour lengths; the iteration best (L_g) and worst (L_b): ``(ib, iw, lg,
        lb)`` of the ants' own tours."""
        s = self._state
        lengths = s.ants.lengths
        np.add.reduce(s.layers.Dflat.take(s.ants.E), axis=0, out=lengths)
        ib = int(lengths.argmin())
        iw = int(lengths.argmax())
        return ib, iw, float(lengths[ib]), float(lengths[iw])

    def _local_search(self, ib: int, lg: float, improved: bool) -> tuple[np.ndarray, float]:
        """Local search (ours) on the iteration best, if near the best so far; the ants' tours
        stay as built. Returns the selected tour (edge ids) and its length."""
        s, p = self._state, self._params
        sel, ls = s.ants.E[:, ib], lg
        if (improved and self._problem.n and p.local_search == "on"
                and lg <= s.best.length * (1.0 + constants.LS_WINDOW)):
            sel, ls = s.local_search(sel, lg)
        return sel, ls

    def _statistics(self, it: int, sel: np.ndarray, ls: float, improved: bool) -> None:
        """Statistics: the best so far, and (improved) the best since the last restart."""
        s = self._state
        best = s.best
        if ls < best.length:
            best.set_points(tour_indices(sel[:, None], s.G)[0], s.layers.X, s.layers.grid)
            best.length = ls  # as summed from D: compared with other tours' sums
            best.iteration = it
        if improved:
            s.control.offer(it, sel, ls)

    def _update_pheromone(self, it: int, cnt: np.ndarray, sel: np.ndarray, ls: float,
                          lb: float, improved: bool) -> None:
        """Pheromone update: formulas 14-15 (improved; MMAS's schedule picks the deposit's
        tour) or 6-7 (classic)."""
        s, p = self._state, self._params
        if not improved:
            update_classic(s.trail, p, s.ants.E_flat, s.ants.lengths)
            return
        ctl = s.control
        deposit_on = None
        if (p.mmas == "on"
                and (it - ctl.last_restart) % best_tour_every(s.iteration - ctl.last_restart) == 0):
            deposit_on = (ctl.rb_edges, ctl.rb_length)
        update_improved(s.trail, p, it, cnt, sel, ls, lb, s.best.length, deposit_on)

    def _record(self, it: int, cnt: np.ndarray, ib: int, iw: int, lg: float, q0: float) -> None:
        """The iteration's histories (best so far, iteration best, stagnation) and tours."""
        s = self._state
        rec = s.records
        rec.history[it - 1] = s.best.exact
        rec.iter_best[it - 1] = lg
        rec.stagnation[it - 1] = s.stagnation.measure(cnt)
        s.iteration = it
        rec.last = LastIteration(s.ants.E, s.ants.lengths, ib, iw, q0, s.layers.grid, s.layers.X)
        s.control.restarted = False

    def _search_control(self, it: int, improved: bool) -> None:
        """Search control: re-initialise the pheromone on stagnation (ours), refine the grids
        once the best has converged (``--refine``)."""
        s, p = self._state, self._params
        if (improved and p.restart == "on" and it < p.iterations
                and stagnated(s.control, it, float(s.records.stagnation[it - 1]),
                              s.best.iteration)):
            self._reinitialise(it)
        if (p.refine and self._problem.n and it < p.iterations
                and s.windows.due(it, s.best.iteration)):
            self._refine(it)

    def _reinitialise(self, it: int) -> None:
        """The stagnation response: pheromone back to its initial value (the best so far is
        kept), as MMAS re-initialises to tau_max."""
        s = self._state
        s.trail.fill(s.trail.tau_max if self._params.mmas == "on" else self._params.tau0)
        s.control.restart(it)

    def _refine(self, it: int) -> None:
        """Re-centre each link's grid on its best lambda after iteration ``it`` (a trust region,
        see algorithm.md and :func:`~planner.colony.refine.refine_grid`), then reset the
        pheromone and rebuild the layered graph."""
        s, p = self._state, self._params
        w, best = s.windows, s.best
        w.last_refine = it
        stalled = not (best.length < w.reference)
        w.reference = best.length
        grid, w.half, near = refine_grid(s.layers.grid, w.half, best.lambdas, best.idx[1:-1],
                                         stalled)
        best.idx = np.concatenate(([0], near, [0])).astype(np.intp)
        w.refines += 1
        s.trail.fill(p.tau0)
        if constants.REFINE_BOOST != 1.0:
            G = s.G
            e = np.arange(self._problem.n + 1) * (G * G) + best.idx[:-1] * G + best.idx[1:]
            s.trail.flat[e] *= constants.REFINE_BOOST
        s.set_layers(layers_for(self._problem, grid, p, w.refines, best.path))


def run_colony(
    start: Sequence[float] | np.ndarray,
    target: Sequence[float] | np.ndarray,
    portals: np.ndarray,
    obstacles: Sequence[Any] = (),
    params: ColonyParams | None = None,
) -> dict[str, Any]:
    """Run a colony to the end and return the CLI's ``"aco"`` JSON object.

    Keys: ``variant, grid, length, path, lambdas, history, best_iteration, iterations, seed,
    restarts, stagnation_history, kernel, elapsed_s`` (plain lists and floats).
    ``elapsed_s`` is the colony's own time: set-up of the grids and obstacle distances plus
    all iterations, excluding imports.
    """
    params = params if params is not None else ColonyParams()
    t0 = time.perf_counter()
    colony = Colony(start, target, portals, obstacles, params)
    snap = colony.run()
    return colony_result(colony, snap, time.perf_counter() - t0)


def colony_result(colony: Colony, snap: ColonySnapshot, elapsed: float) -> dict[str, Any]:
    """The CLI's ``"aco"`` JSON object of one colony at ``snap`` (see :func:`run_colony`)."""
    params = colony.params
    return {
        "variant": params.variant,
        "grid": params.grid,
        "length": float(snap.best_length),
        "path": snap.best_path.tolist(),
        "lambdas": snap.best_lambdas.tolist(),
        "history": snap.history.tolist(),
        "best_iteration": int(snap.best_iteration),
        "iterations": int(snap.iteration),
        "seed": params.seed,
        "restarts": int(snap.restarts),
        "stagnation_history": snap.stagnation_history.tolist(),
        "kernel": colony.kernel,
        "elapsed_s": elapsed,
    }
