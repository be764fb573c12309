"""Small geometric helpers shared by the planner modules: predicates, tolerance, lengths, holes
cut open (a leaf: numpy and shapely only)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon, box

# DE-9IM: the segment's interior meets neither the interior nor the boundary of the other
# geometry. A segment may end on an obstacle (its endpoints are its boundary) but not graze it.
CLEAR_OF = "FF*******"
# The same with the geometries swapped (polygon first, segment second).
CLEAR_OF_T = "F**F*****"
# Two segments that meet at most at endpoints of both.
ENDS_ONLY = "FF*F*****"


def tolerance(bounds: Sequence[float]) -> float:
    """Absolute length below which two points count as the same point.

    Relative to the field's extent, but never below what the coordinates' magnitude lets
    floating point resolve (a 2 m field placed at x = 5e5 still works).
    """
    xmin, ymin, xmax, ymax = bounds
    extent = max(xmax - xmin, ymax - ymin)
    magnitude = max(abs(xmin), abs(ymin), abs(xmax), abs(ymax))
    return max(1e-9 * extent, 1e-12 * magnitude)


def path_length(points: np.ndarray) -> float:
    """Euclidean length of a polyline given as (k, 2) points."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def frozen(a: np.ndarray, dtype: type | None = None) -> np.ndarray:
    """A read-only copy of ``a`` (optionally cast), for the immutable results we hand out."""
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def as_portals(portals: Any) -> np.ndarray:
    """Link lines crossed in order as a float array ``(n, 2, 2)`` (end A, end B), the form the
    colony and the grid optimum take; an empty sequence is ``(0, 2, 2)``.

    Raises:
        ValueError: any other shape.
    """
    out = np.asarray(portals, dtype=float)
    if out.size == 0:
        out = np.zeros((0, 2, 2))
    if out.ndim != 3 or out.shape[1:] != (2, 2):
        raise ValueError(f"portals must have shape (n, 2, 2), got {out.shape}")
    return out


def split_polygons(blockers: Sequence[Polygon], most: int
               ) -> tuple[tuple[Polygon, ...], tuple[set[float], set[float]]]:
    """Every polygon cut into pieces of at most about ``most`` vertices, and the cut lines
    (x values, y values).

    Predicates against a 3000-vertex polygon cost 3000 vertices each; against its pieces,
    a few dozen. A segment's interior meets a polygon (interior or boundary) exactly when it
    meets one of the pieces; it meets the polygon's interior when it meets a piece's interior,
    except when it lies on a cut line, which callers check.
    """
    cuts: tuple[set[float], set[float]] = (set(), set())
    pieces: list[Polygon] = []
    # Every ring's coordinates counted at once (per polygon, ~15 us each: forest's 120 small
    # obstacles cost 2-4 ms per link build); only the big ones are cut.
    small = (shapely.get_num_coordinates(np.asarray(tuple(blockers), dtype=object)) <= most
             ).tolist() if len(blockers) else []
    for b, keep in zip(blockers, small):
        if keep:
            pieces.append(b)
        else:
            pieces += _split(b, most, cuts, 0)
    return tuple(pieces), cuts


def _split(poly: Polygon, most: int, cuts: tuple[set[float], set[float]], depth: int
           ) -> list[Polygon]:
    """Halve a polygon at its median vertex coordinate (between two vertices) until small."""
    n = len(poly.exterior.coords) + sum(len(r.coords) for r in poly.interiors)
    if n <= most or depth > 24:
        return [poly]
    xmin, ymin, xmax, ymax = poly.bounds
    axis = 0 if xmax - xmin >= ymax - ymin else 1
    values = np.unique(shapely.get_coordinates(poly)[:, axis])
    if len(values) < 2:
        return [poly]
    m = len(values) // 2
    cut = float((values[m - 1] + values[m]) / 2)
    cuts[axis].add(cut)
    pad = max(xmax - xmin, ymax - ymin)
    if axis == 0:
        halves = (shapely.box(xmin - pad, ymin - pad, cut, ymax + pad),
                  shapely.box(cut, ymin - pad, xmax + pad, ymax + pad))
    else:
        halves = (shapely.box(xmin - pad, ymin - pad, xmax + pad, cut),
                  shapely.box(xmin - pad, cut, xmax + pad, ymax + pad))
    out: list[Polygon] = []
    for h in halves:
        for part in shapely.get_parts(poly.intersection(h)):
            if part.geom_type == "Polygon" and part.area > 0:
                out += _split(part, most, cuts, depth + 1)
    return out


def cut_holes(poly: Polygon) -> list[Polygon]:
    """A polygon with holes as hole-free pieces that share edges (scenes have no holes).

    Each hole is cut by a vertical line through it, placed in the middle of the widest gap
    between the polygon's vertices' x over the hole, so that no piece meets another at a
    single vertex (which the loader refuses as a zero-width gap). Grown obstacles around a
    room, or a ring of obstacles around S, keep the free space inside them this way.
    """
    if not poly.interiors:
        return [poly]
    hole = poly.interiors[0]
    hx0, _, hx1, _ = hole.bounds
    xs = np.unique(np.concatenate([np.asarray(r.coords)[:, 0]
                                   for r in (poly.exterior, *poly.interiors)]))
    xs = np.concatenate([[hx0], xs[(xs > hx0) & (xs < hx1)], [hx1]])
    k = int(np.argmax(np.diff(xs)))
    x = 0.5 * (xs[k] + xs[k + 1])
    xmin, ymin, xmax, ymax = poly.bounds
    out: list[Polygon] = []
    for side in (box(xmin - 1, ymin - 1, x, ymax + 1), box(x, ymin - 1, xmax + 1, ymax + 1)):
        for g in shapely.get_parts(poly.intersection(side)).tolist():
            if g.geom_type == "Polygon" and g.area > 0:
                out.extend(cut_holes(g))
    return out


def median(values: Sequence[float] | np.ndarray) -> float:
    """The median of finite numbers, as ``np.median`` computes it (the mean of the two middle
    values for an even count), without its masked-array check: that imports ``numpy.ma``,
    20 - 40 ms of every ``antlink solve`` process."""
    a = np.sort(np.asarray(values, dtype=float).ravel())
    k = len(a) // 2
    return float(a[k]) if len(a) % 2 else float((a[k - 1] + a[k]) / 2.0)


class Raster:
    """Grid cells lying wholly inside some polygon shrunk by ``tol``: a sample point of a
    segment in such a cell proves the segment enters a polygon's interior.

    A cheap, vectorised first rejection for the many long candidate segments of a crowded
    scene (a forest of thousands of obstacles); whatever it does not reject still gets the
    exact shapely test, so it never changes an answer. Memory is one byte per cell, at most
    ``4096 ** 2`` cells.
    """

    def __init__(self, polygons: Sequence[Polygon], bounds: Sequence[float], tol: float,
                 most: int = 4096) -> None:
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        self.x0, self.y0 = xmin, ymin
        sizes = [min(x1 - x0, y1 - y0) for x0, y0, x1, y1 in (p.bounds for p in polygons)]
        extent = max(xmax - xmin, ymax - ymin)
        self.h = max(median(sizes) / 8 if len(sizes) >= 64 else extent, extent / most)
        self.shape = (int(math.ceil((xmax - xmin) / self.h)) + 1,
                      int(math.ceil((ymax - ymin) / self.h)) + 1)
        self.grid = np.zeros(self.shape, dtype=bool)
        if len(polygons) < 64:
            # Few (maybe huge) polygons: not worth it, and eroding a spiky 3000-vertex polygon
            # by a few percent of its size costs GEOS seconds and a gigabyte.
            return
        # A cell whose centre is 0.71 h inside the shrunk polygon lies wholly inside it.
        # Round joins: the erosion by a disc is exactly "that far inside" (mitre joins blow
        # up on a spiky concave polygon); 10 % extra covers the arcs' chords.
        core = shapely.multipolygons(list(polygons)).buffer(-1.1 * (tol + 0.7072 * self.h),
                                                            quad_segs=4)
        for part in shapely.get_parts(core):
            if part.is_empty:
                continue
            bx0, by0, bx1, by1 = part.bounds
            i0, j0 = self._index(bx0, by0)
            i1, j1 = self._index(bx1, by1)
            gi, gj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
            ii, jj = gi.ravel(), gj.ravel()
            cx = self.x0 + (ii + 0.5) * self.h
            cy = self.y0 + (jj + 0.5) * self.h
            shapely.prepare(part)
            hit = shapely.contains_xy(part, cx, cy)
            self.grid[ii[hit], jj[hit]] = True

    def _index(self, x: float, y: float) -> tuple[int, int]:
        i = min(max(int((x - self.x0) // self.h), 0), self.shape[0] - 1)
        j = min(max(int((y - self.y0) // self.h), 0), self.shape[1] - 1)
        return i, j

    def blocked(self, segs: np.ndarray) -> np.ndarray:
        """Mask of segments (k, 2, 2) with a sample point in a full cell.

        Coarse samples (every 8 h) first, then every 2 h on the segments still open: a
        polygon's full cells span about its width less 3 h, so most crossings get caught.
        """
        out = self._blocked(segs, 8.0)
        rest = np.flatnonzero(~out)
        out[rest] = self._blocked(segs[rest], 2.0)
        return out

    def _blocked(self, segs: np.ndarray, spacing: float) -> np.ndarray:
        if not len(segs) or not self.grid.any():
            return np.zeros(len(segs), dtype=bool)
        d = segs[:, 1] - segs[:, 0]
        count = np.clip(np.ceil(np.hypot(d[:, 0], d[:, 1]) / (spacing * self.h)), 1, 8192)
        count = count.astype(int)
        out = np.zeros(len(segs), dtype=bool)
        # In chunks, so that a batch of very long segments never allocates much at once.
        step = max(1, (1 << 21) // int(count.max()))
        for a in range(0, len(segs), step):
            c = count[a:a + step]
            seg_of = np.repeat(np.arange(len(c)), c)
            first = np.cumsum(c) - c
            f = (np.arange(len(seg_of)) - first[seg_of] + 0.5) / c[seg_of]
            x = segs[a + seg_of, 0, 0] + f * d[a + seg_of, 0]
            y = segs[a + seg_of, 0, 1] + f * d[a + seg_of, 1]
            i = np.clip(((x - self.x0) // self.h).astype(np.int64), 0, self.shape[0] - 1)
            j = np.clip(((y - self.y0) // self.h).astype(np.int64), 0, self.shape[1] - 1)
            hit = self.grid[i, j]
            out[a:a + step] = np.bincount(seg_of[hit], minlength=len(c)) > 0
        return out


class ObstacleDistance:
    """Distances from points to the nearest of some obstacles: 0 inside or on one, else the
    least point-segment distance to their rings (what ``shapely.distance`` gives for each
    obstacle, the minimum taken exactly). That is the distance to their union, without
    forming the union (forest: ~7 ms per colony, and an edit makes a new one every time).

    A tree of the rings' segments answers many points at once: a 3000-vertex obstacle and a
    1000-link route cost a few ms, not every point against every segment. Immutable; built
    once per obstacle set (``obstacle_distance_for``) and shared by the colonies on it.
    """

    def __init__(self, obstacles: Sequence[Polygon]) -> None:
        self.obstacles = np.asarray(tuple(obstacles), dtype=object).reshape(-1)
        rings = shapely.get_rings(self.obstacles)
        xy = shapely.get_coordinates(rings)
        last = np.cumsum(shapely.get_num_coordinates(rings)) - 1  # no segment starts there
        start = np.setdiff1d(np.arange(len(xy)), last)
        self.segments = shapely.linestrings(np.stack([xy[start], xy[start + 1]], axis=1)) \
            if len(start) else np.zeros(0, dtype=object)
        self._segment_tree = shapely.STRtree(self.segments)
        self._obstacle_tree = shapely.STRtree(self.obstacles)
        shapely.prepare(self.obstacles)  # point-in-polygon on the tree's candidates

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """d(p, obstacles) for each point ``(k, 2)``."""
        pts = shapely.points(np.asarray(points, dtype=float).reshape(-1, 2))
        if not len(self.segments) or not len(pts):
            return np.full(len(pts), np.inf)
        _, dist = self._segment_tree.query_nearest(pts, return_distance=True,
                                                   all_matches=False)
        dist = np.array(dist, dtype=float)
        # Box candidates, then the prepared obstacles: a predicate query would test each point
        # against an unprepared 3000-vertex polygon (0.2 s for 11k points, not 3-30 ms).
        pi, oi = self._obstacle_tree.query(pts)
        dist[pi[shapely.intersects(self.obstacles[oi], pts[pi])]] = 0.0
        return dist


_DISTANCES: dict[int, tuple[tuple, ObstacleDistance]] = {}


def obstacle_distance_for(obstacles: tuple[Polygon, ...]) -> ObstacleDistance:
    """The shared ``ObstacleDistance`` of an obstacle tuple (a scene's: replans after S/T
    moves and the corridors' colonies reuse it). Keyed by the tuple's identity, which the
    entry keeps alive, so a key is never reused by another tuple."""
    hit = _DISTANCES.get(id(obstacles))
    if hit is not None and hit[0] is obstacles:
        return hit[1]
    made = ObstacleDistance(obstacles)
    if len(_DISTANCES) >= 64:
        _DISTANCES.clear()
    _DISTANCES[id(obstacles)] = (obstacles, made)
    return made
