"""The colony's local search (ours): point-exchange descent with segment shifts on one tour.

Pure functions of plain arrays: the distances ``D (n + 1, G, G)`` of the layered graph
(planner/colony/graph.py) and a tour's layer points ``idx (n + 2,)`` (S and T at 0), changed in
place. Two implementations make the same moves bit for bit: numpy (:func:`descend`,
:func:`segment_shift`, the reference) and Python lists (:func:`descend_lists`,
:func:`segment_shift_lists`, for short routes, where a numpy call costs more than its
arithmetic); the compiled loop (planner/colony/_kernel.c) follows the list version operation by
operation. :class:`LocalSearch` is what a colony holds per grid: the distances as lists, made
when first needed, and the results remembered per start tour.

See docs/algorithm.md, "Local search".
"""

from __future__ import annotations

import math
from functools import lru_cache
from operator import add as _add

import numpy as np

from planner.colony import constants
from planner.colony.graph import edge_ids

__all__ = [
    "LocalSearch",
    "descend",
    "descend_lists",
    "distance_lists",
    "local_search",
    "segment_shift",
    "segment_shift_lists",
]

DistanceLists = tuple[list[list[list[float]]], list[list[list[float]]]]
"""``D`` as nested lists ``[k][i][j]`` and transposed per block ``[k][j][i]``."""

_SHIFT_STEPS = np.array([[1], [-1]])
_SHIFT_STEPS.flags.writeable = False


@lru_cache(maxsize=64)
def _shift_tables(n: int, G: int) -> tuple[np.ndarray, np.ndarray]:
    """``k G^2`` per block (the first edge id of block k) and the ``(n, n)`` mask l > r (no run)."""
    kG2 = np.arange(n + 1) * (G * G)
    not_run = ~np.triu(np.ones((n, n), dtype=bool))
    kG2.flags.writeable = False
    not_run.flags.writeable = False
    return kG2, not_run


@lru_cache(maxsize=64)
def _halves(n: int) -> tuple[list[np.ndarray], list[list[int]]]:
    """The odd links, then the even ones (1-based), as arrays and as lists."""
    layers = np.arange(1, n + 1)
    halves = [h for h in (layers[0::2], layers[1::2]) if len(h)]
    return halves, [h.tolist() for h in halves]


def distance_lists(D: np.ndarray) -> DistanceLists:
    """``D`` as the nested lists :func:`descend_lists` reads (made once per grid)."""
    # [k][i][j]: layer k point i -> layer k+1 point j; [k][j][i]
    return D.tolist(), D.transpose(0, 2, 1).tolist()


def segment_shift(D: np.ndarray, idx: np.ndarray) -> bool:
    """The local search's second move: shift a run of consecutive points l..r by one grid
    step (all +1 or all -1) when that shortens the tour; the best such move is applied.

    Point moves alone stall where a stretch of the path must slide sideways as a whole
    (each point is pinned by its neighbours). Every run is scored at once from prefix
    sums of the edge-length changes. Returns True if a move was applied.
    """
    n = len(idx) - 2
    G = D.shape[1]
    Df = D.reshape(-1)
    kG2, not_run = _shift_tables(n, G)  # k G^2: the first edge id of block k
    cur = Df.take(kG2 + idx[:-1] * G + idx[1:])  # edge k: layer k -> k + 1
    sh = idx + _SHIFT_STEPS  # (2, n + 2): every point moved by +1 (row 0) or -1
    ok = (sh[:, 1:-1] >= 0) & (sh[:, 1:-1] < G)  # (2, n): may point i move that way?
    sh = np.clip(sh, 0, G - 1)
    # edge l - 1 into a run starting at l, edge r out of a run ending at r, edges inside
    enter = Df.take(kG2[:-1] + idx[:-2] * G + sh[:, 1:-1]) - cur[:-1]  # (2, n)
    leave = Df.take(kG2[1:] + sh[:, 1:-1] * G + idx[2:]) - cur[1:]  # (2, n)
    inner = Df.take(kG2[1:-1] + sh[:, 1:-2] * G + sh[:, 2:-1]) - cur[1:-1]  # (2, n - 1)
    pre = np.zeros((2, n))
    np.cumsum(inner, axis=1, out=pre[:, 1:])  # pre[:, i]: inner edges 1..i
    bad = np.zeros((2, n + 1))
    np.cumsum(~ok, axis=1, out=bad[:, 1:])  # points among 1..i that cannot move
    # run l..r (1-based, l <= r): enter[l-1] + (pre[r-1] - pre[l-1]) + leave[r-1]
    change = (enter - pre)[:, :, None] + (pre + leave)[:, None, :]  # (2, n, n)
    invalid = not_run | ((bad[:, None, 1:] - bad[:, :-1, None]) != 0)
    change[invalid] = np.inf
    flat = int(change.argmin())
    if not change.flat[flat] < 0.0:
        return False
    d, rest = divmod(flat, n * n)
    lo, hi = divmod(rest, n)
    idx[lo + 1 : hi + 2] += 1 if d == 0 else -1
    return True


def segment_shift_lists(D_rows: list[list[list[float]]], idx: list[int]) -> bool:
    """:func:`segment_shift` on Python lists (the same sums in the same order, the same
    first-minimum choice); ``D_rows`` is ``D.tolist()``."""
    n = len(idx) - 2
    G = len(D_rows[0])
    D = D_rows
    cur = [D[k][idx[k]][idx[k + 1]] for k in range(n + 1)]
    best = math.inf
    arg = None
    for step in (1, -1):
        sh = [i + step for i in idx]
        ok = [0 <= sh[i] < G for i in range(1, n + 1)]  # ok[i - 1]: may point i move?
        sh = [min(max(i, 0), G - 1) for i in sh]  # clipped as segment_shift does
        pre = [0.0] * n  # pre[i]: the inner edges 1..i, summed left to right (cumsum)
        if n > 1:
            acc = D[1][sh[1]][sh[2]] - cur[1]
            pre[1] = acc
            for t in range(1, n - 1):
                acc = acc + (D[t + 1][sh[t + 1]][sh[t + 2]] - cur[t + 1])
                pre[t + 1] = acc
        for lo in range(n):
            if not ok[lo]:
                continue
            head = (D[lo][idx[lo]][sh[lo + 1]] - cur[lo]) - pre[lo]
            for hi in range(lo, n):
                if not ok[hi]:
                    break
                v = head + (pre[hi] + (D[hi + 1][sh[hi + 1]][idx[hi + 2]] - cur[hi + 1]))
                if v < best:
                    best, arg = v, (step, lo, hi)
    if arg is None or not best < 0.0:
        return False
    step, lo, hi = arg
    for i in range(lo + 1, hi + 2):
        idx[i] += step
    return True


def descend(D: np.ndarray, idx: np.ndarray) -> None:
    """The local search's descent on layer points ``idx`` ``(n + 2,)`` (in place), with
    numpy: the reference that :func:`descend_lists` reproduces exactly.

    Move one point at a time to the grid point of its link that is shortest between its
    two neighbours, the odd links together then the even ones (their neighbours are
    fixed, so every move shortens the tour); when no point moves, try shifting a run of
    consecutive points (:func:`segment_shift`); stop when neither helps (or after
    ``LS_MAX_SWEEPS`` sweeps)."""
    halves, _ = _halves(len(idx) - 2)
    for _ in range(constants.LS_MAX_SWEEPS):
        moved = False
        for L in halves:
            c = D[L - 1, idx[L - 1], :] + D[L, :, idx[L + 1]]
            r = np.arange(len(L))
            j = c.argmin(axis=1)
            better = c[r, j] < c[r, idx[L]]
            if better.any():
                idx[L[better]] = j[better]
                moved = True
        if not moved and not segment_shift(D, idx):
            break


def descend_lists(lists: DistanceLists, idx: list[int]) -> None:
    """:func:`descend` on Python lists (``lists`` from :func:`distance_lists`), for short
    routes (n <= LS_PY_MAX_N): the same float operations in the same order, so the same moves
    bit for bit, without the ~1 us a numpy call costs before it touches data (a paper-route
    descent is ~100 calls)."""
    rows, cols = lists
    _, halves = _halves(len(idx) - 2)
    for _ in range(constants.LS_MAX_SWEEPS):
        moved = False
        for half in halves:
            # the points of one half have their neighbours in the other half: moving them
            # one after the other is the same as moving them together (as descend does)
            for k in half:
                c = list(map(_add, rows[k - 1][idx[k - 1]], cols[k][idx[k + 1]]))
                low = min(c)
                if low < c[idx[k]]:
                    idx[k] = c.index(low)  # the first minimum, as argmin
                    moved = True
        if not moved and not segment_shift_lists(rows, idx):
            break


def _improve(D: np.ndarray, edges: np.ndarray, length: float,
             lists: DistanceLists | None) -> tuple[np.ndarray, float] | None:
    """The descended tour ``(edge ids, length)`` if it is shorter than ``length``, else None."""
    n, G = D.shape[0] - 1, D.shape[1]
    if n <= constants.LS_PY_MAX_N:
        pts = [0, *(edges[:-1] % G).tolist(), 0]
        descend_lists(lists if lists is not None else distance_lists(D), pts)
        idx = np.array(pts, dtype=np.intp)
    else:
        idx = np.zeros(n + 2, dtype=np.intp)
        idx[1:-1] = edges[:-1] % G
        descend(D, idx)
    out = edge_ids(idx, G)
    out_len = float(D.reshape(-1).take(out).sum())
    return (out, out_len) if out_len < length else None


def local_search(D: np.ndarray, edges: np.ndarray, length: float,
                 lists: DistanceLists | None = None) -> tuple[np.ndarray, float]:
    """The local search of one tour (edge ids ``(n + 1,)``, its ``length`` as summed from
    ``D``): the improved tour's edge ids and length, or the tour itself if no move shortens
    it. Routes of at most ``LS_PY_MAX_N`` links descend on lists (``lists``, or made here),
    longer ones with numpy; the result is the same."""
    hit = _improve(D, edges, length, lists)
    return (edges, length) if hit is None else hit


class LocalSearch:
    """The local search of one grid's distances, as a colony runs it: :func:`local_search`
    with its results remembered per start tour (a converged colony repeats tours; at most
    ``LS_CACHE_SIZE``, then cleared) and the distances as lists made when first needed."""

    def __init__(self, D: np.ndarray) -> None:
        self.D = D
        self._lists: DistanceLists | None = None
        # start tour -> (edges, length) of its result, None = no gain
        self._cache: dict[bytes, tuple[np.ndarray, float] | None] = {}

    def __call__(self, edges: np.ndarray, length: float) -> tuple[np.ndarray, float]:
        key = edges.tobytes()
        if key in self._cache:
            hit = self._cache[key]
        else:
            if self._lists is None and self.D.shape[0] - 1 <= constants.LS_PY_MAX_N:
                self._lists = distance_lists(self.D)
            hit = _improve(self.D, edges, length, self._lists)
            if len(self._cache) >= constants.LS_CACHE_SIZE:
                self._cache.clear()
            self._cache[key] = hit
        return (edges, length) if hit is None else hit
