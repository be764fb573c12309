"""Baseline: the same colony as ``planner/colony/colony.py`` written as a plain per-ant Python loop.

This is what a direct port of the paper's MATLAB-style pseudo-code looks like: for every
iteration, for every layer, for every ant, build the ant's probability row, draw, move; then
apply the local and global updates edge by edge. It implements the same formulas, the same
lockstep semantics (all ants choose layer k with the pheromone as it was before any of them
crossed block k; the local update of an edge crossed by c ants is applied c times) and consumes
the same random numbers in the same order, so on the same seed it finds the same tours as the
vectorised colony (``aco_speed.py`` checks that). Refine is not implemented here, nor our
additions to the improved variant (MMAS limits, restarts, local search): it is the paper's
dynamics, ``--mmas off --restart off --local-search off``.

Used by ``benchmarks/aco_speed.py`` for the side-by-side speed-up.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely

from planner.colony.constants import DIST_REG, H_MIN, OBSTACLE_REG, TAU_MIN_REL
from planner.colony.graph import grid_lambdas
from planner.colony.params import ColonyParams


def run_loop_colony(start: Sequence[float], target: Sequence[float], portals: np.ndarray,
                    obstacles: Sequence[Any], params: ColonyParams) -> dict[str, Any]:
    """Run the per-ant loop colony; returns length, lambdas, history, best_iteration, elapsed."""
    if params.refine:
        raise ValueError("the loop baseline has no refine")
    if "on" in (params.mmas, params.restart, params.local_search):
        raise ValueError("the loop baseline is the paper's dynamics: mmas, restart and "
                         "local_search must be off")
    t0 = time.perf_counter()
    p = params
    s = np.asarray(start, float)
    t = np.asarray(target, float)
    portals = np.asarray(portals, float).reshape(-1, 2, 2)
    n = len(portals)
    lam = grid_lambdas(p.grid)
    G = len(lam)
    m = p.ants
    rng = np.random.default_rng(p.seed)
    d_st = math.hypot(*(t - s)) or 1.0
    # layer points: layer 0 = S (G copies), layers 1..n = grid points, layer n+1 = T
    layers = [[tuple(s)] * G]
    for a, b in portals:
        layers.append([tuple(a + (b - a) * x) for x in lam])
    layers.append([tuple(t)] * G)
    dist = [[[math.dist(layers[k][i], layers[k + 1][j]) for j in range(G)] for i in range(G)]
            for k in range(n + 1)]
    union = shapely.union_all(list(obstacles)) if len(obstacles) else None
    heur = []  # heur[k][i][j] = eta^beta * gamma^eps for choice block k
    for k in range(n):
        block = []
        for i in range(G):
            row = []
            for j in range(G):
                d = dist[k][i][j]
                q = layers[k + 1][j]
                if p.variant == "classic":
                    row.append(max((1.0 / max(d, DIST_REG * d_st)) ** p.beta, H_MIN))
                    continue
                djt = math.dist(q, tuple(t))
                mu = max(1.0 + (p.mu0 - 1.0) * djt / d_st, 1.0)
                nj = 1.0 if k == n - 1 else float(G)
                eta = 1.0 / (d + mu * djt + 1.0 / nj)
                gamma = 1.0
                if union is not None:
                    gamma = 1.0 / (union.distance(shapely.Point(q)) + OBSTACLE_REG * d_st)
                row.append(max(eta**p.beta * gamma**p.epsilon, H_MIN))
            block.append(row)
        heur.append(block)
    tau = [[[p.tau0] * G for _ in range(G)] for _ in range(n + 1)]
    best_len = math.inf
    best_tour: list[int] = []
    best_it = 0
    history = []
    improved = p.variant == "improved"
    for it in range(1, p.iterations + 1):
        q0 = p.delta * (p.iterations - it) / p.iterations if improved else 0.0
        draws = rng.random((2 if improved else 1, n, m)) if n else np.zeros((2, 0, m))
        tours = [[0] for _ in range(m)]
        for k in range(n):
            for a in range(m):
                i = tours[a][-1]
                w = [tau[k][i][j] ** p.alpha * heur[k][i][j] for j in range(G)]
                if improved and q0 > 0.0 and draws[1, k, a] <= q0:
                    j = max(range(G), key=w.__getitem__)
                else:
                    total = sum(w)
                    acc = 0.0
                    u = 1.0 - draws[0, k, a]
                    j = G - 1
                    for jj in range(G):
                        acc += w[jj]
                        if acc / total >= u:
                            j = jj
                            break
                tours[a].append(j)
        if it == 1:  # ant 0 of the first iteration walks the initial path (see aco.py)
            mid = int(np.abs(lam - 0.5).argmin())
            tours[0] = [0] + [mid] * n
        lengths = []
        for a in range(m):
            tours[a].append(0)
            lengths.append(sum(dist[k][tours[a][k]][tours[a][k + 1]] for k in range(n + 1)))
        ib = min(range(m), key=lengths.__getitem__)
        iw = max(range(m), key=lengths.__getitem__)
        lg, lb = lengths[ib], lengths[iw]
        if lg < best_len:
            best_len, best_tour, best_it = lg, list(tours[ib]), it
        if improved:
            for a in range(m):  # local update, edge by edge (formula 14)
                for k in range(n + 1):
                    i, j = tours[a][k], tours[a][k + 1]
                    tau[k][i][j] = (1.0 - p.local_rate) * tau[k][i][j] + p.local_rate * p.tau0
            factor = (lg - best_len) / best_len
            if p.global_update == "floor":
                factor = max(factor, p.global_floor)
            deposit = (p.q / lg) * factor * (lg + lb) / 2.0
            if factor == 0.0 and p.global_update == "classic":
                deposit = p.q / lg
            for k in range(n + 1):
                for i in range(G):
                    for j in range(G):
                        tau[k][i][j] *= 1.0 - p.rho
            for k in range(n + 1):
                i, j = tours[ib][k], tours[ib][k + 1]
                tau[k][i][j] += p.rho * deposit
        else:
            dep = [[[0.0] * G for _ in range(G)] for _ in range(n + 1)]
            for a in range(m):
                for k in range(n + 1):
                    dep[k][tours[a][k]][tours[a][k + 1]] += p.q / lengths[a]
            for k in range(n + 1):
                for i in range(G):
                    for j in range(G):
                        tau[k][i][j] = (1.0 - p.rho) * tau[k][i][j] + p.rho * dep[k][i][j]
        floor = TAU_MIN_REL * p.tau0
        for k in range(n + 1):
            for i in range(G):
                for j in range(G):
                    if tau[k][i][j] < floor:
                        tau[k][i][j] = floor
        history.append(best_len)
    return {
        "length": best_len,
        "lambdas": [float(lam[j]) for j in best_tour[1:-1]],
        "history": history,
        "best_iteration": best_it,
        "elapsed_s": time.perf_counter() - t0,
    }
