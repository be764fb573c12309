"""What the automatic link build learnt about a scene, reusable after an edit.

The expensive part of building link lines is answering two kinds of local questions:

* is a candidate segment clear of every obstacle (``_Obstacles.clear``)? The answer depends
  only on the obstacles that meet the segment;
* what are the free sectors around a point where a link may end (``_Corners.prepare``)? The
  answer depends only on the obstacles within the probe radius ``r0`` (1e-4 of the field's
  extent) plus tol of the point.

An edit (an obstacle added, moved or deleted, a vertex moved) changes a few obstacles of the
scene's local model (``planner.frame.LocalScene``: after snapping to walls and closing narrow
gaps). ``LinkMemo.reuse`` keeps every answer whose neighbourhood misses all of the changed
obstacles (old and new shapes) and drops the rest; the build then asks again only what it
dropped. Everything global (the nearest-neighbour shortlists, the greedy over all candidates,
the pruning, the widening rounds) is recomputed in full, so the links are exactly those of a
build from scratch: the memo only decides whether an answer is computed or looked up.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from planner.frame import LocalScene

R0 = 1e-4
"""The corner probes' reach, as a fraction of the field's extent (``_Corners.prepare``)."""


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
        self._segs: list[np.ndarray] = []
        self._ok: list[np.ndarray] = []
        self._index: dict[tuple[float, ...], bool] | None = None

    # -- segments ----------------------------------------------------------------------------

    def lookup(self, segs: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fill ``ok`` for the segments answered already; (their indices, the others)."""
        every = np.arange(len(segs))
        if not self._segs:
            return every[:0], every
        if self._index is None:
            keys = np.concatenate(self._segs)
            vals = np.concatenate(self._ok)
            self._index = dict(zip(map(tuple, keys.tolist()), vals.tolist()))
        got = [self._index.get(k) for k in map(tuple, segs.reshape(-1, 4).tolist())]
        known = np.array([g is not None for g in got], dtype=bool)
        if known.any():
            ok[known] = np.array([g for g in got if g is not None], dtype=bool)
        return every[known], every[~known]

    def record(self, segs: np.ndarray, ok: np.ndarray) -> None:
        """Remember the answers for these segments."""
        flat = np.array(segs, dtype=float).reshape(-1, 4)
        self._segs.append(flat)
        self._ok.append(np.array(ok, dtype=bool))
        if self._index is not None:
            self._index.update(zip(map(tuple, flat.tolist()), ok.tolist()))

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
        old = {o.wkb: o for o in self.obstacles}
        new = {o.wkb: o for o in loc.scene.obstacles}
        changed = [o for k, o in old.items() if k not in new] + \
            [o for k, o in new.items() if k not in old]
        segs = np.concatenate(self._segs) if self._segs else np.zeros((0, 4))
        ok = np.concatenate(self._ok) if self._ok else np.zeros(0, dtype=bool)
        points = list(self.sectors)
        if changed:
            boxes = np.array([o.bounds for o in changed], dtype=float)
            # Segments: any changed obstacle whose (padded) box meets the segment's box.
            pad = 4 * self.tol
            tree = shapely.STRtree(shapely.box(*(boxes + [-pad, -pad, pad, pad]).T))
            lo = np.minimum(segs[:, :2], segs[:, 2:])
            hi = np.maximum(segs[:, :2], segs[:, 2:])
            hit, _ = tree.query(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
            keep = np.ones(len(segs), dtype=bool)
            keep[hit] = False
            segs, ok = segs[keep], ok[keep]
            # Corner sectors: any changed obstacle within the probe reach of the point.
            reach = R0 * self.extent + 4 * self.tol
            ptree = shapely.STRtree(shapely.box(*(boxes + [-reach, -reach, reach, reach]).T))
            if points:
                hit, _ = ptree.query(shapely.points(np.array(points, dtype=float)))
                drop = {points[i] for i in hit.tolist()}
                points = [p for p in points if p not in drop]
        if len(segs):
            out._segs.append(segs)
            out._ok.append(ok)
        for p in points:
            out.sectors[p] = self.sectors[p]
            if p in self.reach:
                out.reach[p] = self.reach[p]
        return out
