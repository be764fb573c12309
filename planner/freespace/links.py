"""The automatic link lines: candidates, clearance tests, the greedy set without crossings.

Shortest candidates first (obstacle vertex to obstacle vertex, and vertex to the foot of its
perpendicular on each wall), each kept only if it crosses no obstacle and no kept line; then the
lines that are not needed are pruned, longest first (``planner.freespace.prune``: the
180-degree rule). All in the scene's local frame (``planner.freespace.frame``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import shapely

from planner.freespace.frame import LocalScene
from planner.freespace.linkmemo import LinkMemo, segment_keys
from planner.freespace.prune import Corners, prune
from planner.freespace.rings import order_key, ring_points
from planner.geometry import CLEAR_OF_T, split_polygons
from planner.scene.model import Scene

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

_NEAREST = 12


def automatic_links(loc: LocalScene, memo: LinkMemo | None = None) -> np.ndarray:
    """Free link lines for a scene (in its local frame), deterministic order, shortest first.

    ``memo`` (a nearby scene's answers, ``LinkMemo.reuse``) supplies the local predicates it
    still holds; the answers computed here are added to it. The result does not depend on it.
    """
    scene, tol = loc.scene, loc.tol
    verts = vertices(scene)
    if len(verts) == 0:
        return np.zeros((0, 2, 2))
    # scipy.spatial costs ~0.2-0.4 s to import: only scenes with automatic links pay for it
    from scipy.spatial import cKDTree

    corners = Corners(scene, verts, tol, memo)
    corners.prepare([tuple(v) for v in verts.tolist()])
    tree = cKDTree(verts)
    obstacles = Obstacles(scene, loc, verts, memo)
    cands = _candidates(scene, verts, tree, _NEAREST, tol, obstacles)
    maximal = _greedy(cands, tol, memo=memo)
    kept = prune(maximal, corners, memo, 0)
    missing = corners.violations(kept)
    nearest = _NEAREST
    rounds = 0
    while missing and nearest < len(verts):
        # The nearest-neighbour shortlist missed a needed line: widen it for those vertices
        # and carry on from the same maximal set (it stays free of crossings).
        nearest = min(nearest * 4, len(verts))
        extra = _candidates(scene, verts, tree, nearest, tol, obstacles, only=missing)
        # Without the candidates kept already: a copy never crosses its twin, so the greedy
        # kept both, and the prune's reuse of a base scene's (one decision per segment) was
        # lost on every edit of forest.
        extra = extra[~np.isin(segment_keys(extra), segment_keys(maximal))]
        maximal = _greedy(extra, tol, kept=maximal)
        rounds += 1
        kept = prune(maximal, corners, memo, rounds)
        missing = corners.violations(kept)
    order = np.lexsort((order_key(kept[:, 0, 1]), order_key(kept[:, 0, 0]),
                        order_key(np.hypot(*(kept[:, 1] - kept[:, 0]).T))))
    return kept[order]


def vertices(scene: Scene) -> np.ndarray:
    xy = ring_points(scene.obstacles)
    return np.unique(xy, axis=0) if len(xy) else np.zeros((0, 2))


def _candidates(scene: Scene, verts: np.ndarray, tree: cKDTree, nearest: int, tol: float,
                obstacles: Obstacles, only: Sequence[int] | None = None) -> np.ndarray:
    """Free candidate segments, sorted by length: vertex-vertex pairs and vertex-wall feet.

    Pairs are each vertex with its ``nearest`` neighbours (a k-d tree query, so memory is
    linear in the vertices, never n x n).
    """
    n = len(verts)
    src = np.arange(n) if only is None else np.asarray(sorted(only), dtype=int)
    k = min(nearest + 1, n)
    # A few more than k, and all of them within rounding of the k-th distance: which of two
    # equidistant vertices is "nearer" must not depend on the scene's scale or position.
    dist, near = tree.query(verts[src], k=min(k + 8, n))
    dist = np.asarray(dist).reshape(len(src), -1)
    near = np.asarray(near).reshape(len(src), -1)
    within = dist <= dist[:, k - 1:k] * (1 + 1e-9)
    a = np.repeat(src, near.shape[1])[within.ravel()]
    b = near.ravel()[within.ravel()]
    keep = a != b
    # Each unordered pair once, in (low, high) order: as one int64 code, since np.unique
    # over rows (axis=0) costs ~20x more than over numbers (forest: 4.5 ms an edit).
    lo, hi = np.minimum(a[keep], b[keep]), np.maximum(a[keep], b[keep])
    code = np.unique(lo.astype(np.int64) * n + hi)
    pairs = np.stack([code // n, code % n], axis=1)
    segs = [np.stack([verts[pairs[:, 0]], verts[pairs[:, 1]]], axis=1)]
    xmin, ymin, xmax, ymax = scene.bounds
    x, y = verts[src].T
    feet = np.stack([np.stack([np.full_like(x, xmin), y], axis=1),
                     np.stack([np.full_like(x, xmax), y], axis=1),
                     np.stack([x, np.full_like(y, ymin)], axis=1),
                     np.stack([x, np.full_like(y, ymax)], axis=1)], axis=1)  # (m, 4, 2)
    base = np.broadcast_to(verts[src][:, None, :], feet.shape)
    far = np.hypot(*(feet - base).transpose(2, 0, 1)) > tol
    segs.append(np.stack([base[far], feet[far]], axis=1))
    arr = np.concatenate(segs).reshape(-1, 2, 2)
    if not len(arr):
        return np.zeros((0, 2, 2))
    # Which vertex each segment leaves (and, for vertex pairs, reaches): a segment heading
    # into an obstacle's corner at either end is blocked, whatever lies beyond.
    ia = np.concatenate([pairs[:, 0], np.repeat(src, 4)[far.ravel()]])
    ib = np.concatenate([pairs[:, 1], np.full(int(far.sum()), -1)])
    into = obstacles.wedges.into(ia, arr[:, 1] - arr[:, 0])
    pair = ib >= 0
    into[pair] |= obstacles.wedges.into(ib[pair], arr[pair, 0] - arr[pair, 1])
    arr = arr[~into]
    arr = arr[_free(scene, arr, tol, obstacles)]
    lengths = np.hypot(*(arr[:, 1] - arr[:, 0]).T)
    return arr[np.argsort(order_key(lengths), kind="stable")]


class Wedges:
    """The obstacles' interior angles at every vertex, for a vectorised first rejection: a
    segment leaving a vertex strictly inside an obstacle's angle there enters the obstacle.

    Exact but for the angular margin (far above atan2's rounding), so it never rejects a
    segment the shapely test would accept.
    """

    MARGIN = 1e-7

    def __init__(self, scene: Scene, verts: np.ndarray) -> None:
        self.count = np.zeros(len(verts), dtype=int)
        self.first = np.zeros(len(verts), dtype=int)
        self.start = self.width = np.zeros(0)
        if not scene.obstacles:
            return
        # Every ring at once, oriented with the obstacle on each edge's left (exteriors
        # counter-clockwise, holes clockwise); rings are closed, so vertex k's successor is
        # row k + 1 and the first vertex's predecessor the ring's last distinct one.
        polys = shapely.orient_polygons(np.array(scene.obstacles, dtype=object))
        rings = shapely.get_rings(polys)
        xy = shapely.get_coordinates(rings)
        size = shapely.get_num_coordinates(rings)
        begin = np.cumsum(size) - size
        row = np.delete(np.arange(len(xy)), begin + size - 1)  # the distinct vertices
        ring_of = np.repeat(np.arange(len(rings)), size - 1)
        prev_row = np.where(row == begin[ring_of], begin[ring_of] + size[ring_of] - 2, row - 1)
        c, prev, nxt = xy[row], xy[prev_row], xy[row + 1]
        a0 = np.arctan2(nxt[:, 1] - c[:, 1], nxt[:, 0] - c[:, 0])
        a1 = np.arctan2(prev[:, 1] - c[:, 1], prev[:, 0] - c[:, 0])
        # verts are sorted by (x, y), the order of complex numbers: a binary search finds each.
        owner = np.searchsorted(verts[:, 0] + 1j * verts[:, 1], c[:, 0] + 1j * c[:, 1])
        order = np.argsort(owner, kind="stable")
        self.start = a0[order]
        self.width = np.mod(a1 - a0, 2 * math.pi)[order]
        self.count = np.bincount(owner, minlength=len(verts))
        self.first = np.cumsum(self.count) - self.count

    def into(self, at: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Mask: direction ``d[k]`` from vertex ``at[k]`` lies strictly inside an obstacle's
        angle at that vertex (a vertex shared by touching obstacles has one angle each)."""
        out = np.zeros(len(at), dtype=bool)
        if not len(at) or not len(self.start):
            return out
        phi = np.arctan2(d[:, 1], d[:, 0])
        cnt = self.count[at]
        for j in range(int(cnt.max())):
            k = np.flatnonzero(cnt > j)
            occ = self.first[at[k]] + j
            rel = np.mod(phi[k] - self.start[occ], 2 * math.pi)
            out[k] |= (rel > self.MARGIN) & (rel < self.width[occ] - self.MARGIN)
        return out


class Obstacles:
    """The scene's obstacles prepared for many segment tests: small pieces in a tree, and a
    copy shrunk by tol for a cheap first rejection (made on first use, for a big batch)."""

    BIG = 2048
    """Batches at least this big first go through the raster and the shrunk copy."""

    def __init__(self, scene: Scene, loc: LocalScene, verts: np.ndarray,
                 memo: LinkMemo | None = None) -> None:
        self.wedges = Wedges(scene, verts)
        self.loc = loc
        self.memo = memo
        self.empty = not scene.obstacles
        self._tree: shapely.STRtree | None = None

    def _exact(self) -> tuple[np.ndarray, shapely.STRtree]:
        if self._tree is None:
            pieces, _ = split_polygons(self.loc.scene.obstacles, 32)
            self.pieces = np.array(pieces, dtype=object)
            shapely.prepare(self.pieces)
            self._tree = shapely.STRtree(self.pieces)
        return self.pieces, self._tree

    def clear(self, segs: np.ndarray) -> np.ndarray:
        """Mask of segments whose interior misses every obstacle (interior and boundary)."""
        ok = np.ones(len(segs), dtype=bool)
        if self.empty or not len(segs):
            return ok
        todo = np.arange(len(segs))
        if self.memo is not None:
            known, todo = self.memo.lookup(segs, ok)
        if len(todo):
            ok[todo] = self._clear(segs[todo])
            if self.memo is not None:
                self.memo.record(segs[todo], ok[todo])
        return ok

    def _clear(self, segs: np.ndarray) -> np.ndarray:
        ok = np.ones(len(segs), dtype=bool)
        if len(segs) >= self.BIG:
            # Cheap rejections that never change an answer (what they reject, the exact test
            # rejects too): the raster's full cells, then sample points deep inside an
            # obstacle (7 points: long candidates from a vertex deep in a notch of a big
            # polygon cross its spikes).
            ok &= ~self.loc.raster().blocked(segs)
            core = self.loc.shrunk()
            for f in (0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875):
                idx = np.flatnonzero(ok)
                xy = segs[idx, 0] + f * (segs[idx, 1] - segs[idx, 0])
                ok[idx] = ~shapely.contains_xy(core, xy[:, 0], xy[:, 1])
        rest = np.flatnonzero(ok)
        pieces, tree = self._exact()
        lines = shapely.linestrings(segs[rest])
        si, oi = tree.query(lines, predicate="intersects")
        # The polygon first, so that shapely uses its prepared form: CLEAR_OF transposed.
        clear = shapely.relate_pattern(pieces[oi], lines[si], CLEAR_OF_T)
        ok[rest[si[~clear]]] = False
        return ok


def _free(scene: Scene, segs: np.ndarray, tol: float, obstacles: Obstacles) -> np.ndarray:
    """Mask of segments whose interior misses every obstacle and does not run along a wall."""
    xmin, ymin, xmax, ymax = scene.bounds
    a, b = segs[:, 0], segs[:, 1]
    on_wall = ((np.abs(a[:, 0] - xmin) <= tol) & (np.abs(b[:, 0] - xmin) <= tol)) | \
              ((np.abs(a[:, 0] - xmax) <= tol) & (np.abs(b[:, 0] - xmax) <= tol)) | \
              ((np.abs(a[:, 1] - ymin) <= tol) & (np.abs(b[:, 1] - ymin) <= tol)) | \
              ((np.abs(a[:, 1] - ymax) <= tol) & (np.abs(b[:, 1] - ymax) <= tol))
    ok = ~on_wall & (np.hypot(*(b - a).T) > tol)
    idx = np.flatnonzero(ok)
    ok[idx] = obstacles.clear(segs[idx])
    return ok


def _greedy(cands: np.ndarray, tol: float, kept: np.ndarray | None = None,
            memo: LinkMemo | None = None) -> np.ndarray:
    """Keep candidates in order unless they cross an already kept segment (``kept`` first).

    The pairs that could conflict (padded bounding boxes overlap: an STRtree query) are
    tested all at once, vectorised; only the keep-or-drop pass over the candidates, in
    order, is a Python loop, and it reads booleans. The first round (no ``kept``) records its
    conflicts in ``memo``, and takes those of a base scene's first round from it: whether two
    segments conflict depends on nothing but their coordinates.
    """
    first = 0 if kept is None else len(kept)
    segs = cands if kept is None else np.concatenate([kept.reshape(-1, 2, 2), cands])
    if not len(segs):
        return segs.reshape(-1, 2, 2)
    flat = segs.reshape(-1, 4)
    boxes = _Envelopes(flat, 10 * tol)
    known = memo.known_conflicts(flat) if memo is not None and kept is None else None
    if known is None:
        li, ej = _pairs(flat, boxes, tol, np.arange(first, len(segs)), first)
    else:
        (kl, ke), fresh = known
        fl, fe = _pairs(flat, boxes, tol, fresh, 0, skip=fresh)
        li, ej = np.concatenate([kl, fl]), np.concatenate([ke, fe])
    if memo is not None and kept is None:
        memo.record_conflicts(flat, li, ej)
    order = np.argsort(li, kind="stable")
    li, ej = li[order], ej[order]
    starts = np.searchsorted(li, np.arange(len(segs) + 1)).tolist()
    earlier_of = ej.tolist()
    alive = [True] * first + [False] * (len(segs) - first)
    for k in range(first, len(segs)):
        a, b = starts[k], starts[k + 1]
        alive[k] = a == b or not any([alive[j] for j in earlier_of[a:b]])
    return segs[np.array(alive, dtype=bool)]


class _Envelopes:
    """The segments' bounding boxes grown by ``pad``, and which of them overlap (touching
    edges count, as for GEOS envelopes)."""

    BRUTE = 1 << 22
    """Queries of at most this many (row, box) tests are answered by numpy at once: an edit
    queries ~100 rows, and making ~3000 shapely boxes and their tree cost more (~3 ms)."""

    def __init__(self, flat: np.ndarray, pad: float) -> None:
        self.x0 = np.minimum(flat[:, 0], flat[:, 2]) - pad
        self.y0 = np.minimum(flat[:, 1], flat[:, 3]) - pad
        self.x1 = np.maximum(flat[:, 0], flat[:, 2]) + pad
        self.y1 = np.maximum(flat[:, 1], flat[:, 3]) + pad
        self._boxes: np.ndarray | None = None
        self._tree: shapely.STRtree | None = None

    def query(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs (position in ``rows``, box) whose boxes overlap, as ``STRtree.query``."""
        if len(rows) * len(self.x0) <= self.BRUTE:
            hit = ((self.x0[rows, None] <= self.x1[None, :])
                   & (self.x1[rows, None] >= self.x0[None, :])
                   & (self.y0[rows, None] <= self.y1[None, :])
                   & (self.y1[rows, None] >= self.y0[None, :]))
            qi, qj = np.nonzero(hit)
            return qi, qj
        if self._tree is None:
            self._boxes = shapely.box(self.x0, self.y0, self.x1, self.y1)
            self._tree = shapely.STRtree(self._boxes)
        assert self._boxes is not None  # made with the tree
        qi, qj = self._tree.query(self._boxes[rows])
        return qi, qj


def _pairs(flat: np.ndarray, boxes: _Envelopes, tol: float,
           rows: np.ndarray, first: int, skip: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Conflicting pairs (later, earlier) among the segments with one of them in ``rows``
    (and the later one at ``first`` or beyond). ``skip``: rows whose pairs with each other
    are found from the later side only (the rows queried are all of them)."""
    earlier: list[np.ndarray] = []
    later: list[np.ndarray] = []
    in_skip = np.zeros(len(flat), dtype=bool)
    if skip is not None:
        in_skip[skip] = True
    step = 1 << 16
    for lo in range(0, len(rows), step):
        part = rows[lo:lo + step]
        qi, qj = boxes.query(part)  # boxes: the envelope test is exact
        qi = part[qi]
        if skip is None:
            keep = qj < qi  # a candidate against anything before it
        else:
            # Either order, but a pair of two queried rows only once (from its later one).
            keep = (qj != qi) & (~in_skip[qj] | (qj < qi))
        qi, qj = qi[keep], qj[keep]
        hi, lo_ = np.maximum(qi, qj), np.minimum(qi, qj)
        keep = hi >= first
        hi, lo_ = hi[keep], lo_[keep]
        hit = _conflicts(flat[hi], flat[lo_], tol)
        later.append(hi[hit])
        earlier.append(lo_[hit])
    if not later:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    return np.concatenate(later), np.concatenate(earlier)


def _conflicts(s1: np.ndarray, s2: np.ndarray, tol: float) -> np.ndarray:
    """Mask over pairs of segments (rows px, py, qx, qy): True where the two meet anywhere
    but at an endpoint shared by both (within 10 tol: a near-touch counts as a touch)."""
    px, py, qx, qy = s1.T
    ax, ay, bx, by = s2.T
    rx, ry = qx - px, qy - py
    sx, sy = bx - ax, by - ay
    len_r = np.hypot(rx, ry)
    len_s = np.hypot(sx, sy)
    d1 = sx * (py - ay) - sy * (px - ax)
    d2 = sx * (qy - ay) - sy * (qx - ax)
    d3 = rx * (ay - py) - ry * (ax - px)
    d4 = rx * (by - py) - ry * (bx - px)
    e_s = tol * len_s * 10
    e_r = tol * len_r * 10
    proper = (((d1 > e_s) & (d2 < -e_s)) | ((d1 < -e_s) & (d2 > e_s))) & \
        (((d3 > e_r) & (d4 < -e_r)) | ((d3 < -e_r) & (d4 > e_r)))

    def inside(x: np.ndarray, y: np.ndarray, ox: np.ndarray, oy: np.ndarray, vx: np.ndarray,
               vy: np.ndarray, length: np.ndarray, dist: np.ndarray,
               eps: np.ndarray) -> np.ndarray:
        """The point (x, y) on the other segment's line, strictly between its ends."""
        safe = np.where(length > 0, length, 1.0)
        t = ((x - ox) * vx + (y - oy) * vy) / (safe * safe)
        margin = tol / safe * 10
        return (np.abs(dist) <= eps) & (length > 0) & (margin < t) & (t < 1 - margin)

    return (proper | inside(px, py, ax, ay, sx, sy, len_s, d1, e_s)
            | inside(qx, qy, ax, ay, sx, sy, len_s, d2, e_s)
            | inside(ax, ay, px, py, rx, ry, len_r, d3, e_r)
            | inside(bx, by, px, py, rx, ry, len_r, d4, e_r))
