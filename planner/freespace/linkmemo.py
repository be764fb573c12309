"""What the automatic link build learnt about a scene, reusable after an edit.

The expensive part of building link lines is answering two kinds of local questions:

* is a candidate segment clear of every obstacle (``links.Obstacles.clear``)? The answer depends
  only on the obstacles that meet the segment;
* what are the free sectors around a point where a link may end (``prune.Corners.prepare``), and
  do given link directions there cut them into parts of at most 180 degrees
  (``prune.Corners.ok``)? The answers depend only on the obstacles within the probe radius ``r0``
  (1e-4 of the field's extent) plus tol of the point.

An edit (an obstacle added, moved or deleted, a vertex moved) changes a few obstacles of the
scene's local model (``planner.freespace.frame.LocalScene``: after snapping to walls and closing
narrow gaps). ``LinkMemo.reuse`` keeps every answer whose neighbourhood misses all of the changed
obstacles (old and new shapes) and drops the rest; the build then asks again only what it dropped.
Everything global (the nearest-neighbour shortlists, the greedy over all candidates, the pruning,
the widening rounds) is recomputed in full, so the links are exactly those of a build from scratch:
the memo only decides whether an answer is computed or looked up.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from planner.freespace.frame import LocalScene

R0 = 1e-4
"""The corner probes' reach, as a fraction of the field's extent (``prune.Corners.prepare``)."""


class LinkMemo:
    """Answers to the link build's local predicates for one scene (local frame).

    ``sectors``/``reach`` are the corner sectors by point; segment answers are kept as arrays
    (rows x0, y0, x1, y1) with a dict made for lookups when first needed.
    """

    def __init__(self, loc: LocalScene) -> None:
        self.bounds = tuple(loc.world.bounds)
        self.tol = loc.tol
        self.extent = max(loc.scene.bounds[2] - loc.scene.bounds[0],
                          loc.scene.bounds[3] - loc.scene.bounds[1])
        self.obstacles: tuple[Polygon, ...] = tuple(loc.scene.obstacles)
        self.sectors: dict[tuple[float, float], list[tuple[float, float]]] = {}
        self.reach: dict[tuple[float, float], float] = {}
        self.oks: dict[tuple[float, float], dict[tuple[float, ...], bool]] = {}
        self._segs: list[np.ndarray] = []
        self._ok: list[np.ndarray] = []
        self._sorted: tuple[np.ndarray, np.ndarray] | None = None
        # The greedy's first round: its segments' keys (sorted), their rows, and its
        # conflicting pairs (later row, earlier row).
        self._conflicts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        # The prune of every round: this build's, and the base scene's (by round number), and
        # the points whose sectors the edit may have changed.
        self._prunes: dict[int, tuple] = {}
        self._base_prunes: dict[int, tuple] = {}
        self.dirty: set[tuple[float, float]] = set()
        # The cells: this build's (its links, its cells), the base scene's, and the obstacles
        # (old and new shapes) the edit changed (planner.freespace.cells.decompose_again).
        self.cells: tuple[np.ndarray, tuple[Polygon, ...]] | None = None
        self.base_cells: tuple[np.ndarray, tuple[Polygon, ...]] | None = None
        self.changed: list[Polygon] = []

    # -- segments ----------------------------------------------------------------------------

    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """Every held segment as one 32-byte key, sorted, and its answer (made when needed)."""
        if self._sorted is None:
            keys = segment_keys(np.concatenate(self._segs))
            vals = np.concatenate(self._ok)
            order = np.argsort(keys, kind="stable")
            self._sorted = keys[order], vals[order]
        return self._sorted

    def lookup(self, segs: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fill ``ok`` for the segments answered already; (their indices, the others)."""
        every = np.arange(len(segs))
        if not self._segs:
            return every[:0], every
        keys, vals = self._table()
        q = segment_keys(segs)
        pos = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
        known = keys[pos] == q  # the bytes, so -0.0 and 0.0 differ: a miss, never wrong
        ok[known] = vals[pos[known]]
        return every[known], every[~known]

    def record(self, segs: np.ndarray, ok: np.ndarray) -> None:
        """Remember the answers for these segments."""
        self._segs.append(np.array(segs, dtype=float).reshape(-1, 4))
        self._ok.append(np.array(ok, dtype=bool))
        self._sorted = None

    # -- conflicts between candidates (pure: they depend on the two segments alone) ----------

    def record_conflicts(self, segs: np.ndarray, later: np.ndarray, earlier: np.ndarray
                         ) -> None:
        """Remember the first greedy round's segments and conflicting pairs (row numbers)."""
        keys = segment_keys(segs)
        order = np.argsort(keys, kind="stable")
        ks = keys[order]
        if len(ks) > 1 and (ks[1:] == ks[:-1]).any():
            self._conflicts = None  # a segment twice: rows would be ambiguous
            return
        self._conflicts = (ks, order, np.array(later), np.array(earlier))

    def known_conflicts(self, segs: np.ndarray
                        ) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray] | None:
        """For a first greedy round over ``segs``: the conflicting pairs (later, earlier rows)
        among the segments the recorded round also had, and the rows of the others (whose
        pairs are still to test); None when nothing is recorded or the rows are ambiguous.

        Two segments of both rounds were tested in the recorded one exactly when their boxes
        overlap, as now, so its answer for them is complete.
        """
        if self._conflicts is None:
            return None
        ks, order, later, earlier = self._conflicts
        q = segment_keys(segs)
        pos = np.minimum(np.searchsorted(ks, q), len(ks) - 1)
        match = ks[pos] == q
        rows = np.flatnonzero(match)
        old = order[pos[match]]
        if len(np.unique(old)) != len(old):
            return None  # a segment twice in this round
        inv = np.full(len(ks), -1)
        inv[old] = rows
        li, ej = inv[later], inv[earlier]
        both = (li >= 0) & (ej >= 0)
        li, ej = li[both], ej[both]
        if (li <= ej).any():
            return None  # the common segments' order changed: cannot happen, stay safe
        return (li, ej), np.flatnonzero(~match)

    # -- prune decisions -----------------------------------------------------------------------

    def record_prune(self, rnd: int, links: np.ndarray, order: np.ndarray,
                     removed: np.ndarray) -> None:
        """Remember round ``rnd``'s prune: its links, their order and which were removed."""
        rank = np.empty(len(links), dtype=int)
        rank[order] = np.arange(len(links))
        keys = segment_keys(links)
        rows = np.argsort(keys, kind="stable")
        self._prunes[rnd] = (np.array(links), rank, np.array(removed), keys[rows], rows)

    def base_prune(self, rnd: int) -> tuple | None:
        """The base scene's prune of round ``rnd`` (for ``planner.freespace.prune``), or None."""
        return self._base_prunes.get(rnd)

    @property
    def segment_count(self) -> int:
        """How many segment answers are held."""
        return sum(len(a) for a in self._segs)

    # -- reuse after an edit -----------------------------------------------------------------

    def reuse(self, loc: LocalScene) -> LinkMemo | None:
        """A memo for ``loc`` (a nearby scene) holding the answers its edit cannot change, or
        None when nothing can be reused (other bounds: another frame and tolerance)."""
        if tuple(loc.world.bounds) != self.bounds or loc.tol != self.tol:
            return None
        out = LinkMemo(loc)
        old = _by_wkb(self.obstacles)
        new = _by_wkb(loc.scene.obstacles)
        changed = [o for k, o in old.items() if k not in new] + \
            [o for k, o in new.items() if k not in old]
        segs = np.concatenate(self._segs) if self._segs else np.zeros((0, 4))
        ok = np.concatenate(self._ok) if self._ok else np.zeros(0, dtype=bool)
        points = list(self.sectors)
        if changed:
            # An edit changes a handful of obstacles: a box test against each, vectorised.
            boxes = np.array([o.bounds for o in changed], dtype=float)
            # Segments: any changed obstacle whose (padded) box meets the segment's box.
            lo = np.minimum(segs[:, :2], segs[:, 2:])
            hi = np.maximum(segs[:, :2], segs[:, 2:])
            keep = ~_meets(lo, hi, boxes, 4 * self.tol)
            segs, ok = segs[keep], ok[keep]
            # Corner sectors: any changed obstacle within the probe reach of the point.
            if points:
                xy = np.array(points, dtype=float)
                near = _meets(xy, xy, boxes, R0 * self.extent + 4 * self.tol)
                out.dirty = {p for p, n in zip(points, near.tolist()) if n}
                points = [p for p, n in zip(points, near.tolist()) if not n]
        if len(segs):
            out._segs.append(segs)
            out._ok.append(ok)
        out._conflicts = self._conflicts  # no edit changes whether two segments conflict
        out.base_cells, out.changed = self.cells, changed
        out._base_prunes = self._prunes
        for p in points:
            out.sectors[p] = self.sectors[p]
            if p in self.reach:
                out.reach[p] = self.reach[p]
            if p in self.oks:
                out.oks[p] = self.oks[p]  # shared: its answers hold in both scenes
        return out


def _by_wkb(polygons: tuple[Polygon, ...]) -> dict[bytes, Polygon]:
    """The polygons by their exact binary form (one vectorised call)."""
    if not polygons:
        return {}
    arr = np.array(polygons, dtype=object)
    return dict(zip(shapely.to_wkb(arr).tolist(), polygons))


def segment_keys(segs: np.ndarray) -> np.ndarray:
    """Segments (x0, y0, x1, y1) as 32-byte keys (their exact bits), for sorting and search."""
    flat = np.ascontiguousarray(np.asarray(segs, dtype=np.float64).reshape(-1, 4))
    return flat.view(np.dtype((np.void, 32))).ravel()


def _meets(lo: np.ndarray, hi: np.ndarray, boxes: np.ndarray, pad: float) -> np.ndarray:
    """Mask of the boxes (lo, hi) (k, 2) meeting any of ``boxes`` (m, 4) grown by ``pad``."""
    out = np.zeros(len(lo), dtype=bool)
    for x0, y0, x1, y1 in boxes.tolist():
        out |= (lo[:, 0] <= x1 + pad) & (hi[:, 0] >= x0 - pad) & \
            (lo[:, 1] <= y1 + pad) & (hi[:, 1] >= y0 - pad)
    return out
