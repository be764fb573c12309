"""A map's blocked cells as polygon obstacles that cover them (docs/scene-format.md, "ROS maps").

Occupied cells (and unknown ones, by default) are *blocked* and become polygon obstacles that
**cover every blocked cell entirely** (the whole square, not just its centre), so a path
keeping the robot radius R from the obstacles keeps R + half a cell from every blocked cell's
centre, as a costmap built from the same grid sees it. Cells that touch only at a corner are
first joined by one more cell (a zero-width gap is no passage), every row's runs of cells
become boxes merged with ``unary_union``, holes (free pockets inside an obstacle, out of reach)
are filled unless S or T is inside, and each outline is simplified *outward only*
(:func:`cover_outline`): a run of outline vertices is replaced by one straight edge only when
every vertex it drops lies on the obstacle's side of that edge, at most ``TOLERANCE`` (one
cell) from it, so the new edge runs through free cells and never into a blocked one (the
staircase of a slanted wall becomes the edge along its outer corners). A new edge may not
come closer than ``GAP`` (one cell) to another outline, a field wall, or to S/T closer than
the radius plus a cell, unless the outline it replaces was already that close: every gap
between obstacles stays at least one cell wide (it was, in cells) and S/T lose no clearance.

Everything here is in cell units with y up, on the grid alone (no YAML, no file):
:mod:`planner.formats.rosmap` reads the map and scales the outlines to metres, and the loader's
checks then validate them like any scene's obstacles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry.polygon import orient

from planner.geometry import cut_holes

__all__ = ["TOLERANCE", "GAP", "blocked_runs", "grid_polygons", "cover_outline"]

TOLERANCE = 1.0
"""Cells: how far a simplified outline may run outside the blocked cells it covers."""
GAP = 1.0
"""Cells: how close a simplified edge may come to another outline or wall (if the outline it
replaces was not already closer)."""
_EPS = 1e-9  # cell units: outlines are on the integer lattice, so this is only rounding


def _join_diagonals(blocked: np.ndarray) -> np.ndarray:
    """Cells touching only at a corner get a shared neighbour blocked (no zero-width gaps)."""
    b = blocked.copy()
    for _ in range(b.size):
        a, r = b[:-1, :-1], b[:-1, 1:]
        c, d = b[1:, :-1], b[1:, 1:]
        main = a & d & ~r & ~c
        anti = r & c & ~a & ~d
        if not (main.any() or anti.any()):
            return b
        b[:-1, 1:] |= main  # block the top-right cell of the 2 x 2 window
        b[:-1, :-1] |= anti
    return b  # pragma: no cover - each round blocks a cell


def blocked_runs(blocked: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of blocked cells, row by row: (row, first column, column past the last) of
    each, in row order (the boxes the outlines are unioned from)."""
    h, w = blocked.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = blocked
    edges = np.diff(padded, axis=1)
    rows, starts = np.nonzero(edges == 1)
    _, ends = np.nonzero(edges == -1)  # same row order: one end per start
    return rows, starts, ends


def _cell_polygons(blocked: np.ndarray, keep: Sequence[shapely.Point]) -> list[shapely.Polygon]:
    """The blocked cells merged into polygons (cell units, y up), holes filled unless a keep
    point lies in one, collinear staircase corners dropped; exterior CCW, holes CW."""
    h, _ = blocked.shape
    rows, starts, ends = blocked_runs(blocked)
    if not len(rows):
        return []
    y0 = (h - 1 - rows).astype(float)
    boxes = shapely.box(starts.astype(float), y0, ends.astype(float), y0 + 1.0)
    parts = []
    for g in shapely.get_parts(shapely.union_all(boxes)).tolist():
        if g.geom_type != "Polygon":
            continue
        holes = [r for r in g.interiors
                 if any(shapely.Polygon(r).contains(p) for p in keep)]
        # simplify(0) drops the collinear corners of the staircase along straight runs
        parts.append(orient(shapely.simplify(shapely.Polygon(g.exterior, holes), 0.0), 1.0))
    if len(parts) > 1:  # blocked cells inside a filled pocket are part of its filling now
        polys = np.array(parts, dtype=object)
        inner, outer = shapely.STRtree(polys).query(polys, predicate="within")
        inside = np.zeros(len(parts), dtype=bool)
        inside[inner[inner != outer]] = True
        parts = [p for p, drop in zip(parts, inside.tolist()) if not drop]
    return parts


def grid_polygons(blocked: np.ndarray, keep: Sequence[shapely.Point] = (),
                  clear: float = 0.0) -> list[shapely.Polygon]:
    """Blocked cells as simplified polygons without holes that cover every blocked cell, in
    cell units with y up (cell (i, j) of an image of H rows covers x in [j, j + 1], y in
    [H - 1 - i, H - i]).

    A hole (free cells enclosed by blocked ones) is filled unless one of the ``keep`` points
    (S, T) lies in it; an obstacle keeping a hole (the walls around a room) is cut into
    pieces that share edges, as scenes have no holes. Outlines are simplified outward only
    (:func:`cover_outline`), keeping ``GAP`` from each other and the image's edges, and
    ``clear + GAP`` (``clear``: the robot radius in cells) from the keep points unless they
    were closer already.
    """
    h, w = blocked.shape
    parts = _cell_polygons(_join_diagonals(blocked), keep)
    parts = cover_outline(parts, (float(w), float(h)), keep, clear)
    return [piece for poly in parts for piece in cut_holes(poly)]


class _Outlines:
    """Every ring's edges (the cells' outlines) and the edges that replace runs of them, for
    the clearance checks of :func:`cover_outline`."""

    def __init__(self, rings: list[np.ndarray], size: tuple[float, float]) -> None:
        ends = [np.stack([r, np.roll(r, -1, axis=0)], axis=1) for r in rings]
        self.ring = np.concatenate([np.full(len(e), k) for k, e in enumerate(ends)])
        self.index = np.concatenate([np.arange(len(e)) for e in ends])
        self.segs = shapely.linestrings(np.concatenate(ends))
        self.replaced = np.zeros(len(self.segs), dtype=bool)
        self.first = np.concatenate([[0], np.cumsum([len(e) for e in ends])[:-1]])
        self.tree = shapely.STRtree(self.segs)
        w, h = size
        self.walls = shapely.linestrings([[(0, 0), (w, 0)], [(w, 0), (w, h)],
                                          [(w, h), (0, h)], [(0, h), (0, 0)]])
        self.chords: list[tuple[shapely.LineString, int, int, int]] = []  # earlier rings
        self.chord_tree: shapely.STRtree | None = None
        self.ring_chords: list[tuple[shapely.LineString, int, int, int]] = []  # this ring

    def replace(self, ring: int, i: int, j: int, n: int, chord: shapely.LineString) -> None:
        """Edges i .. j - 1 of a ring (of n edges) are replaced by ``chord``."""
        k = self.first[ring] + np.arange(i, j) % n
        self.replaced[k] = True
        self.ring_chords.append((chord, ring, i, j))

    def end_ring(self) -> None:
        if self.ring_chords:
            self.chords += self.ring_chords
            self.ring_chords = []
            self.chord_tree = shapely.STRtree([c[0] for c in self.chords])

    def near(self, ring: int, i: int, j: int, n: int, chord: shapely.LineString,
             reach: float) -> np.ndarray:
        """The other outline pieces within ``reach`` of a candidate edge replacing edges
        i .. j - 1 of a ring: the edges before and after it (which meet it at its ends),
        those it replaces and those already replaced are left out."""
        idx = self.tree.query(chord, predicate="dwithin", distance=reach)
        idx = idx[~self.replaced[idx]]
        same = self.ring[idx] == ring
        rel = (self.index[idx] - (i - 1)) % n  # edge i - 1 is 0, edge j is j - i + 1
        idx = idx[~same | (rel > j - i + 1)]
        out = list(self.segs[idx])
        if self.chord_tree is not None:
            for c in self.chord_tree.query(chord, predicate="dwithin", distance=reach).tolist():
                out.append(self.chords[c][0])
        if self.ring_chords:  # earlier edges of this ring, but not the one ending at i
            geoms = np.array([c[0] for c in self.ring_chords], dtype=object)
            ci = np.array([c[2] for c in self.ring_chords])
            cj = np.array([c[3] for c in self.ring_chords])
            hit = shapely.dwithin(geoms, chord, reach) & (cj != i) & ~((ci == 0) & (j == n))
            out += list(geoms[hit])
        walls = self.walls[shapely.dwithin(self.walls, chord, reach)]
        return np.array(out + list(walls), dtype=object)


def _fits(v: np.ndarray, i: int, j: int, n: int) -> bool:
    """Vertices i + 1 .. j - 1 all on the obstacle's side of the edge i -> j (left of it, or
    on it) and within ``TOLERANCE`` of it: the new edge only adds free area, at most a cell
    deep."""
    a, b = v[i], v[j % n]
    mid = v[np.arange(i + 1, j) % n]
    d = b - a
    length = math.hypot(*d)
    rel = mid - a
    cross = d[0] * rel[:, 1] - d[1] * rel[:, 0]
    if (cross < -_EPS * length).any():
        return False
    t = np.clip(rel @ d / (length * length), 0.0, 1.0)
    dist = np.hypot(*(rel - t[:, None] * d).T)
    return bool((dist <= TOLERANCE + _EPS).all())


def _candidates(v: np.ndarray, i: int, n: int) -> list[int]:
    """The ends j > i + 1 for which the edge i -> j may replace vertices i + 1 .. j - 1, by
    the cone of directions that keeps them on its left within the tolerance (a necessary
    condition; :func:`_fits` decides). In increasing order; j = n is vertex 0 again."""
    x0, y0 = v[i]
    rx, ry = v[(i + 1) % n] - v[i]
    lo, hi = -math.inf, math.inf
    out = []
    for j in range(i + 1, n + 1):
        px, py = v[j % n][0] - x0, v[j % n][1] - y0
        a = math.atan2(rx * py - ry * px, rx * px + ry * py)
        if j > i + 1 and lo - 1e-12 <= a <= hi + 1e-12 and (i > 0 or j < n):
            out.append(j)
        length = math.hypot(px, py)
        hi = min(hi, a)
        lo = max(lo, a - (math.asin(TOLERANCE / length) if length > TOLERANCE else math.pi / 2))
        if lo > hi + 1e-12 or abs(a) > 3.0:
            break
    return out


def _clear(v: np.ndarray, i: int, j: int, n: int, ring: int, outlines: _Outlines,
           keep: Sequence[shapely.Point], keep_reach: float) -> bool:
    """The edge i -> j comes no closer than ``GAP`` to other outlines and walls (and than
    ``keep_reach`` to S/T) where the vertices it replaces were not already that close, and
    its pocket (the free area it adds) holds neither S nor T."""
    chain_pts = v[np.arange(i, j + 1) % n]
    chord = shapely.LineString([chain_pts[0], chain_pts[-1]])
    chain = shapely.LineString(chain_pts)
    others = outlines.near(ring, i, j, n, chord, GAP)
    if len(others):
        new = shapely.distance(chord, others)
        close = new < GAP - _EPS
        if close.any() and (new[close] < shapely.distance(chain, others[close]) - _EPS).any():
            return False
    if keep:
        pocket = shapely.Polygon(chain_pts)
        for p in keep:
            new_d = chord.distance(p)
            if new_d < keep_reach - _EPS and new_d < chain.distance(p) - _EPS:
                return False
            if pocket.is_valid and pocket.covers(p):
                return False
    return True


def _cover_ring(v: np.ndarray, ring: int, outlines: _Outlines, keep: Sequence[shapely.Point],
                keep_reach: float) -> np.ndarray:
    """The vertices kept of one ring (interior on the left, vertex 0 a corner of its convex
    hull): greedily the longest edge from each kept vertex that fits and keeps clear."""
    n = len(v)
    kept = [0]
    i = 0
    while i < n:
        j = i + 1
        for cand in reversed(_candidates(v, i, n)[-24:]):  # longest first, a bounded search
            if _fits(v, i, cand, n) and _clear(v, i, cand, n, ring, outlines, keep,
                                               keep_reach):
                j = cand
                outlines.replace(ring, i, j, n,
                                 shapely.LineString([v[i], v[j % n]]))
                break
        if j < n:
            kept.append(j)
        i = j
    outlines.end_ring()
    return v[kept]


def cover_outline(parts: list[shapely.Polygon], size: tuple[float, float],
                  keep: Sequence[shapely.Point] = (), clear: float = 0.0
                  ) -> list[shapely.Polygon]:
    """Simplify cell polygons (cell units, exterior CCW and holes CW, vertices on the
    lattice) outward only, so each result *covers* its polygon: a run of vertices becomes
    one edge when they all lie on the obstacle's side of it within ``TOLERANCE``, and the
    edge keeps ``GAP`` from every other outline and the walls of a field of ``size`` cells
    (and ``clear + GAP`` from the ``keep`` points) unless the run was already closer. A
    result that is not a valid polygon covering the original, or that meets another result
    or holds a keep point, is replaced by the original (never seen on a test map)."""
    if not parts:
        return parts
    rings = []
    for poly in parts:
        for r in (poly.exterior, *poly.interiors):
            c = np.asarray(r.coords)[:-1]
            rings.append(np.roll(c, -int(np.lexsort((c[:, 1], c[:, 0]))[0]), axis=0))
    outlines = _Outlines(rings, size)
    simple = [_cover_ring(r, k, outlines, keep, clear + GAP) for k, r in enumerate(rings)]
    out: list[shapely.Polygon] = []
    k = 0
    for poly in parts:
        m = 1 + len(poly.interiors)
        out.append(shapely.Polygon(simple[k], simple[k + 1:k + m]))
        k += m
    orig = np.array(parts, dtype=object)
    new = np.array(out, dtype=object)
    ok = shapely.is_valid(new) & shapely.covers(new, orig)
    left, right = shapely.STRtree(new).query(new, predicate="intersects")
    ok[left[left != right]] = False
    for p in keep:
        ok &= ~shapely.intersects(new, p) | shapely.intersects(orig, p)
    return list(np.where(ok, new, orig).tolist())
