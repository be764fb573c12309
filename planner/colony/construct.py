"""The ants' walks (the construct phase of the numpy reference; ACOTSP's ``ants.c``).

:class:`Ants` holds the buffers and lookup tables of one colony's walks (made once per
(re)start) and the random numbers, drawn a chunk of iterations at a time. All ants of an
iteration are computed together: the roulette wheel (formulas 4 / 10) and the greedy rule
(formula 12) of every ant are one ``searchsorted`` per layer into a table of per-row
cumulative weights (docs/algorithm.md, "The sampling kernel"). The compiled loop
(planner/colony/_kernel.c) writes the same tours into the same buffers (``E``, ``lengths``,
``W``, ``table``).
"""

from __future__ import annotations

import numpy as np

from planner.colony import constants
from planner.colony.params import ColonyParams

__all__ = ["Ants"]


class Ants:
    """The walks of ``m`` ants over ``n`` links of ``G`` points (buffers, tables, draws).

    Attributes read by the other phases: ``E`` ``(n + 1, m)`` this iteration's edge ids
    (``E_flat`` a flat view), ``lengths`` ``(m,)``, ``W`` and ``table`` (the weights and the
    sampling rows, also the compiled loop's), ``nd`` (uniforms per ant and layer: 2 for the
    improved variant, the second for the greedy choice).
    """

    def __init__(self, n: int, G: int, params: ColonyParams) -> None:
        p = params
        m = p.ants
        nG = n * G
        self.n, self.G = n, G
        self.E = np.empty((n + 1, m), dtype=np.intp)  # this iteration's edge ids
        self.E_flat = self.E.reshape(-1)
        self.lengths = np.empty(m)
        self.W = np.empty((nG, G))
        self.table = np.empty((2 * nG, G))  # sampling rows, then greedy rows
        self._cdf = self.table[:nG]
        self._greedy = self.table[nG:]
        self._table_flat = self.table.reshape(-1)
        self._ss = self._table_flat.searchsorted
        # short rows (G <= MATMUL_CUMSUM_MAX_G): per-row cumulative sums as W @ upper-triangular
        # ones (the same sums in the same order as cumsum on rows, much cheaper), and row
        # totals and offsets as full (nG, G) arrays (numpy runs same-shape operations as one
        # loop, column broadcasts as one loop per row); long rows: cumsum and broadcasts
        rowid = np.arange(2 * nG, dtype=float)[:, None]
        self._tri: np.ndarray | None  # None for long rows (cumsum instead of the matmul)
        if G <= constants.MATMUL_CUMSUM_MAX_G:
            self._tri = np.triu(np.ones((G, G)))
            self._last_col = (np.arange(nG * G, dtype=np.intp) // G * G + G - 1).reshape(nG, G)
            rowid = np.repeat(rowid, G, axis=1)
        else:
            self._tri = None
        self._rowid_s = rowid[:nG]  # row r of the table is offset by r
        self._rowid_g = rowid[nG:]
        self._greedy[...] = self._rowid_g + 1.0  # any monotone content: the table stays sorted
        self._steps = (np.arange(G)[None, :] >= np.arange(G)[:, None]).astype(float)
        self._layer_off1 = (np.arange(n) * G + 1.0)[:, None]
        flat_pos = np.arange(2 * nG * G, dtype=np.intp)
        self._jtab_take = (flat_pos % G).astype(float).take  # table position -> point j
        self._J = np.zeros((n + 2, m))  # point index per layer (S, T: 0), as floats: exact
        self._J_rows = list(self._J[1 : n + 1])
        self._edge_base = (np.arange(n + 1) * float(G * G))[:, None]
        # random numbers: drawn in chunks of whole iterations (the same stream as one draw per
        # iteration); the per-iteration queries are derived from them per chunk
        self.nd = 2 if p.variant == "improved" else 1
        chunk = max(1, min(p.iterations, constants.DRAW_CHUNK // max(1, self.nd * n * m)))
        self._draw_buf = np.empty((chunk, self.nd, n, m))
        self._query_buf = np.empty((chunk, n, m))
        self._greedy_buf = np.empty((chunk, n, m), dtype=bool)
        self._offset_buf = np.empty((chunk, n, m))
        self._draw_start = 0
        self._draw_count = 0
        self._queries = self._query_buf[:0]
        self._query_delta: float | None = None  # the delta the cached queries were made with

    def _fill_queries(self, i0: int, rng: np.random.Generator, params: ColonyParams) -> None:
        """Queries of iterations ``i0 + 1 ..`` (0-based ``i0``): the layer offset ``k G + 1``
        minus the roulette draw, plus ``n G`` where the greedy draw is <= q0 (greedy rows).

        The draws of a chunk of iterations come from one generator call into a preallocated
        buffer (the same stream as one call per iteration); after a change of delta the
        queries of the current chunk are recomputed from the same draws.
        """
        p = params
        if not (self._draw_start <= i0 < self._draw_start + self._draw_count):
            self._draw_count = min(len(self._draw_buf), p.iterations - i0)
            self._draw_start = i0
            rng.random(out=self._draw_buf[: self._draw_count])
        c = self._draw_count
        draws = self._draw_buf[:c]
        query = self._query_buf[:c]
        np.subtract(self._layer_off1, draws[:, 0], out=query)  # (c, n, m)
        if self.nd == 2:
            its = np.arange(self._draw_start + 1, self._draw_start + c + 1)
            q0 = p.delta * (p.iterations - its) / p.iterations
            q0[q0 <= 0.0] = -1.0  # q0 = 0: no greedy choice at all (draws may be 0.0)
            greedy = self._greedy_buf[:c]
            offset = self._offset_buf[:c]
            np.less_equal(draws[:, 1], q0[:, None, None], out=greedy)
            np.multiply(greedy, float(self.n * self.G), out=offset)  # n G or 0 (exactly)
            np.add(query, offset, out=query)
        self._queries = query
        self._query_delta = p.delta

    def weights(self, tau_choice: np.ndarray, H: np.ndarray, alpha: float) -> np.ndarray:
        """W = tau^alpha * eta^beta * gamma^epsilon for every choice row (formulas 4 / 10).

        tau^alpha as exp(alpha log tau): numpy's vectorised exp and log are faster than its
        scalar pow loop (tau >= tau_min > 0 always)."""
        W = self.W
        if alpha == 1.0:
            np.multiply(tau_choice, H, W)
        else:
            np.log(tau_choice, W)
            np.multiply(W, alpha, W)
            np.exp(W, W)
            np.multiply(W, H, W)
        return W

    def construct(self, it: int, q0: float, improved: bool, tau_choice: np.ndarray,
                  H: np.ndarray, rng: np.random.Generator, params: ColonyParams) -> None:
        """Every ant's walk S -> link 1 -> ... -> link n of iteration ``it``: edge ids into
        ``E``. ``tau_choice``: the pheromone of the n choice blocks as ``(n G, G)`` rows."""
        n = self.n
        k = it - 1 - self._draw_start
        if k >= len(self._queries) or self._query_delta != params.delta:
            self._fill_queries(it - 1, rng, params)
            k = it - 1 - self._draw_start
        query = self._queries[k]  # (n, m): k G + 1 - u (+ n G for a greedy choice)
        W = self.weights(tau_choice, H, params.alpha)  # one row per (block k, point i)
        # Row r = k*G + i of the table holds r + (cumulative probabilities of row i of
        # block k), ending exactly at r + 1; rows nG + r (improved) hold the greedy choice
        # (argmax, formula 12) as a step from r' to r' + 1 at the argmax column.
        # A query r + u, u in (0, 1], found with searchsorted, lands in row r at the
        # roulette-wheel choice: one vectorised lookup per layer for all ants.
        cdf = self._cdf
        if self._tri is not None:
            np.matmul(W, self._tri, cdf)
            np.divide(cdf, self._table_flat.take(self._last_col), cdf)  # row totals
        else:
            np.cumsum(W, axis=1, out=cdf)
            np.divide(cdf, cdf[:, -1:], cdf)
        np.add(cdf, self._rowid_s, cdf)
        if improved and q0 > 0.0:
            greedy = self._greedy
            self._steps.take(W.argmax(axis=1), 0, greedy, "clip")
            np.add(greedy, self._rowid_g, greedy)
        # walk: the query of an ant at point j of layer k is j + query[k]; searchsorted
        # returns the table position of its choice (row, column); the chosen points j
        # go straight into J (the points of every ant on every layer)
        ss = self._ss
        jt = self._jtab_take
        J = self._J_rows
        q = query[0]  # every ant starts at S (point 0 of layer 0)
        for k in range(n - 1):
            jt(ss(q), None, J[k], "clip")
            q = J[k] + query[k + 1]
        jt(ss(q), None, J[n - 1], "clip")
        # edge ids k G^2 + i G + j from consecutive points (the step to T lands on 0)
        Jx = self._J
        Ef = np.multiply(Jx[:-1], float(self.G))
        np.add(Ef, Jx[1:], out=Ef)
        np.add(Ef, self._edge_base, out=self.E, casting="unsafe")  # exact small integers
