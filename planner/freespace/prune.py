"""The 180-degree rule that prunes the automatic link lines.

A link line may go if, at both of its ends, no free angle then exceeds 180 degrees: ``Corners``
holds the free sectors around every point where a link can end; ``prune`` drops links longest
first while the rule holds (re-deciding only what an edit can change when a memo holds a base
scene's decisions). With every corner of every cell at most 180 degrees (and no cell wrapping
an obstacle, which the same rule excludes) each cell is convex.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np
import shapely

from planner.freespace.linkmemo import R0, LinkMemo, segment_keys
from planner.freespace.rings import order_key, ring_edges
from planner.scene.model import Scene

_ANGLE_EPS = 1e-9


class Corners:
    """The free sectors around every point where a link can end, for the 180-degree rule."""

    def __init__(self, scene: Scene, verts: np.ndarray, tol: float,
                 memo: LinkMemo | None = None) -> None:
        self.scene = scene
        self.tol = tol
        self.verts = verts
        self.index = {tuple(v): i for i, v in enumerate(verts.tolist())}
        # A memo's sectors and reaches are shared (and extended) in place.
        self._sectors: dict[tuple[float, float], list[tuple[float, float]]] = \
            memo.sectors if memo is not None else {}
        self._reach: dict[tuple[float, float], float] = memo.reach if memo is not None else {}
        # ok() answers by point, then by the link angles asked about (a pure function of the
        # point's sectors and those angles: prune and violations ask many again).
        self._oks: dict[tuple[float, float], dict[tuple[float, ...], bool]] = \
            memo.oks if memo is not None else {}
        # Every obstacle edge once, in a tree: the rays at a point are the edges within tol.
        self._edges = ring_edges(scene.obstacles)
        self._lines = shapely.linestrings(self._edges) if len(self._edges) else None
        self._edge_tree = shapely.STRtree(self._lines) if len(self._edges) else None
        self._tree: shapely.STRtree | None = None

    def _inside(self, xy: np.ndarray) -> np.ndarray:
        """Mask of probe points inside an obstacle's interior.

        Tested obstacle by obstacle (an STRtree query), not against their union: a probe lies
        closer to its corner than half the distance to any other edge and strictly between
        the corner's boundary rays, so it is never on an obstacle's boundary, and then it is
        inside the union exactly when it is inside one obstacle (and the union of a big scene
        costs more than all the probes).
        """
        out = np.zeros(len(xy), dtype=bool)
        if not self.scene.obstacles or not len(xy):
            return out
        if self._tree is None:
            self._tree = shapely.STRtree(self.scene.obstacles)
        hit, _ = self._tree.query(shapely.points(xy), predicate="within")
        out[hit] = True
        return out

    def sectors(self, p: tuple[float, float]) -> list[tuple[float, float]]:
        """Free angular sectors (start angle, width) at p between fixed boundary rays."""
        if p not in self._sectors:
            self.prepare([p])
        return self._sectors[p]

    def prepare(self, points: Sequence[tuple[float, float]]) -> None:
        """Work out the sectors of many points at once: one tree query for the edges at all
        of them, one for their probe radii, one containment test for every probe."""
        todo = list(dict.fromkeys(p for p in points if p not in self._sectors))
        if not todo:
            return
        xmin, ymin, xmax, ymax = self.scene.bounds
        r0 = R0 * max(xmax - xmin, ymax - ymin)
        near: list[list[int]] = [[] for _ in todo]
        dmin = np.full(len(todo), np.inf)
        if self._edge_tree is not None:
            pts = shapely.points(np.array(todo, dtype=float))
            pi, ei = self._edge_tree.query(pts, predicate="dwithin", distance=self.tol)
            for i, e in zip(pi.tolist(), ei.tolist()):
                near[i].append(e)
            # Probe well short of any other obstacle: a passable gap may be 1e-9 wide.
            qi, qe = self._edge_tree.query(pts, predicate="dwithin", distance=r0)
            assert self._lines is not None  # made with the edge tree
            d = shapely.distance(self._lines[qe], pts[qi])
            far = d > self.tol
            np.minimum.at(dmin, qi[far], d[far])
        # The walls too: a probe beyond a wall a few tol away reads a passable wall gap as
        # blocked, its sector drops out of the 180-degree rule and its link line is pruned.
        xy0 = np.array(todo, dtype=float).reshape(-1, 2)
        walls = np.abs(np.concatenate([xy0 - (xmin, ymin), xy0 - (xmax, ymax)], axis=1))
        walls[walls <= self.tol] = np.inf
        dmin = np.minimum(dmin, walls.min(axis=1))
        pending: list[tuple[tuple[float, float], list[tuple[float, float]]]] = []
        probes: list[tuple[float, float]] = []
        for k, p in enumerate(todo):
            angles, reach = self._fixed_rays(p, self._edges[near[k]])
            self._reach[p] = reach
            if not angles:
                self._sectors[p] = [(0.0, 2 * math.pi)]
                continue
            cands = []
            for i, a0 in enumerate(angles):
                a1 = angles[(i + 1) % len(angles)]
                width = 2 * math.pi if len(angles) == 1 else (a1 - a0) % (2 * math.pi)
                if width > _ANGLE_EPS:
                    cands.append((a0, width))
            r = min(r0, 0.1 * reach, 0.5 * float(dmin[k]))
            probes += [(p[0] + r * math.cos(a0 + w / 2), p[1] + r * math.sin(a0 + w / 2))
                       for a0, w in cands]
            pending.append((p, cands))
        if not pending:
            return
        xy = np.array(probes, dtype=float).reshape(-1, 2)
        free = (xy[:, 0] > xmin) & (xy[:, 0] < xmax) & (xy[:, 1] > ymin) & (xy[:, 1] < ymax)
        free &= ~self._inside(xy)
        at = 0
        for p, cands in pending:
            self._sectors[p] = [c for c, f in zip(cands, free[at:at + len(cands)].tolist())
                                if f]
            at += len(cands)

    def _fixed_rays(self, p: tuple[float, float], edges: np.ndarray
                    ) -> tuple[list[float], float]:
        """Directions of the obstacle edges (those given, within tol of p) and walls leaving
        p, and the length of the shortest such edge."""
        tol = self.tol
        rays: list[float] = []
        xmin, ymin, xmax, ymax = self.scene.bounds
        reach = max(xmax - xmin, ymax - ymin)
        for a, b in edges.tolist():
            for end in (a, b):
                if math.dist(end, p) > tol:
                    rays.append(math.atan2(end[1] - p[1], end[0] - p[0]))
                    reach = min(reach, math.dist(end, p))
        x, y = p
        if abs(x - xmin) <= tol or abs(x - xmax) <= tol:
            if y < ymax - tol:
                rays.append(math.pi / 2)
            if y > ymin + tol:
                rays.append(-math.pi / 2)
        if abs(y - ymin) <= tol or abs(y - ymax) <= tol:
            if x < xmax - tol:
                rays.append(0.0)
            if x > xmin + tol:
                rays.append(math.pi)
        uniq: list[float] = []
        for a in sorted(r % (2 * math.pi) for r in rays):
            if not uniq or a - uniq[-1] > _ANGLE_EPS:
                uniq.append(a)
        if len(uniq) > 1 and uniq[0] + 2 * math.pi - uniq[-1] <= _ANGLE_EPS:
            uniq.pop()
        return uniq, reach

    def ok(self, p: tuple[float, float], link_angles: Sequence[float]) -> bool:
        """True if the links at p leave no free sub-sector wider than 180 degrees."""
        known = self._oks.get(p)
        if known is None:
            known = self._oks[p] = {}
        key = tuple(link_angles)
        hit = known.get(key)
        if hit is None:
            hit = known[key] = self._ok(p, link_angles)
        return hit

    def _ok(self, p: tuple[float, float], link_angles: Sequence[float]) -> bool:
        sectors = self._sectors.get(p)
        if sectors is None:
            sectors = self.sectors(p)
        # A free angle of pi + d between boundary rays, the shorter of them reach long, dents
        # its cell by at most d * reach: allow d only while that stays within tol, the
        # convexity check's tolerance (a fixed 1e-7 let a needle's apex dent a cell by 8 tol).
        slack = min(1e-7, self.tol / self._reach.get(p, math.inf))
        limit = math.pi + slack
        turn = 2 * math.pi
        for a0, width in sectors:
            if width <= limit:
                continue  # no part of it can be wider
            hi = width - _ANGLE_EPS
            prev = 0.0
            for c in sorted([c for c in [(a - a0) % turn for a in link_angles]
                             if _ANGLE_EPS < c < hi]):
                if c - prev > limit:
                    return False
                prev = c
            if width - prev > limit:
                return False
        return True

    def violations(self, links: np.ndarray) -> list[int]:
        """Vertices (indices into verts) where the links leave a free angle over 180 degrees."""
        at = _angles_at(links)
        bad = []
        for i, v in enumerate(self.verts.tolist()):
            if not self.ok(tuple(v), list(at.get(tuple(v), {}).values())):
                bad.append(i)
        return bad


def _angles_at(links: np.ndarray) -> dict[tuple[float, float], dict[int, float]]:
    """For every link end point: link index -> direction (radians) of that link leaving it."""
    at: dict[tuple[float, float], dict[int, float]] = {}
    flat = np.asarray(links, dtype=float).reshape(-1, 4)
    # The differences in numpy (the same IEEE subtractions, each way: a - b is not -(b - a)
    # when both are 0.0), math.atan2 by map: ~3x less than a loop of tuples.
    out = map(math.atan2, (flat[:, 3] - flat[:, 1]).tolist(), (flat[:, 2] - flat[:, 0]).tolist())
    back = map(math.atan2, (flat[:, 1] - flat[:, 3]).tolist(), (flat[:, 0] - flat[:, 2]).tolist())
    for k, (ax, ay, bx, by), fa, fb in zip(range(len(flat)), flat.tolist(), out, back):
        at.setdefault((ax, ay), {})[k] = fa
        at.setdefault((bx, by), {})[k] = fb
    return at


def prune(links: np.ndarray, corners: Corners, memo: LinkMemo | None = None,
           rnd: int = 0) -> np.ndarray:
    """Drop links, longest first, while every end keeps all free angles within 180 degrees.

    With ``memo`` holding a base scene's prune of the same round, only the links whose
    decision the edit can change are decided again (``_prune_again``); the result is the same.
    """
    if len(links) == 0:
        return links
    lengths = np.hypot(*(links[:, 1] - links[:, 0]).T)
    ends = [(tuple(a), tuple(b)) for a, b in links.tolist()]
    at = _angles_at(links)
    corners.prepare(list(at))
    order = np.argsort(-order_key(lengths), kind="stable")
    removed = None
    if memo is not None:
        base = memo.base_prune(rnd)
        if base is not None:
            removed = _prune_again(links, ends, at, order, corners, memo, base)
    if removed is None:
        removed = np.zeros(len(links), dtype=bool)
        for k in order.tolist():
            a, b = ends[k]
            rest_a = [ang for j, ang in at[a].items() if j != k]
            rest_b = [ang for j, ang in at[b].items() if j != k]
            if corners.ok(a, rest_a) and corners.ok(b, rest_b):
                removed[k] = True
                del at[a][k]
                del at[b][k]
    if memo is not None:
        memo.record_prune(rnd, links, order, removed)
    return links[~removed]


def _prune_again(links: np.ndarray, ends: list, at: dict, order: np.ndarray,
                 corners: Corners, memo: LinkMemo, base: tuple) -> np.ndarray | None:
    """The prune's decisions from a base scene's, re-deciding only what may differ.

    A link's decision depends on its two ends' sectors and on the links at its ends not yet
    removed when its turn comes. Links of both scenes take the base's decision unless one of
    their ends is dirty (its sectors were recomputed, or a link there is new or gone) or a
    link at one of their ends, earlier in the order, was decided otherwise; those are decided
    again in order (a heap), and a changed decision queues the later links at its ends. None
    (decide everything) when the two scenes order their common links differently.
    """
    b_links, b_rank, b_removed, b_keys, b_rows = base
    keys = segment_keys(links)
    pos = np.minimum(np.searchsorted(b_keys, keys), len(b_keys) - 1)
    match = b_keys[pos] == keys
    brow = np.where(match, b_rows[pos], -1)
    matched = brow[match]
    if len(np.unique(matched)) != len(matched):
        return None
    in_order = order[match[order]]
    if len(in_order) > 1 and not (np.diff(b_rank[brow[in_order]]) > 0).all():
        return None
    rank = np.empty(len(links), dtype=int)
    rank[order] = np.arange(len(links))
    removed = np.zeros(len(links), dtype=bool)
    removed[match] = b_removed[matched]
    dirty = set(memo.dirty)
    gone = np.ones(len(b_links), dtype=bool)
    gone[matched] = False
    for a, b in b_links[gone].tolist():
        dirty.add(tuple(a))
        dirty.add(tuple(b))
    fresh = np.flatnonzero(~match).tolist()
    for k in fresh:
        dirty.update(ends[k])
    seeds = set(fresh)
    seeds.update(k for k, (a, b) in enumerate(ends) if a in dirty or b in dirty)
    heap = [int(rank[k]) for k in seeds]
    heapq.heapify(heap)
    queued = set(seeds)
    while heap:
        r = heapq.heappop(heap)
        k = int(order[r])
        a, b = ends[k]
        rest_a = [ang for j, ang in at[a].items() if j != k and not (removed[j] and rank[j] < r)]
        rest_b = [ang for j, ang in at[b].items() if j != k and not (removed[j] and rank[j] < r)]
        dec = corners.ok(a, rest_a) and corners.ok(b, rest_b)
        if dec != removed[k]:
            removed[k] = dec
            for j in (*at[a], *at[b]):
                if rank[j] > r and j not in queued:
                    queued.add(j)
                    heapq.heappush(heap, int(rank[j]))
    return removed
