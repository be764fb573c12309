"""The obstacle checks: vertex lists validated into counter-clockwise polygons.

Every obstacle of a scene file, and every polygon the program makes (the configuration space's
grown obstacles, a map's outlines), goes through :func:`check_obstacles`: simple, not
degenerate, inside the field, pairwise disjoint or sharing edges. Each rule runs over all
obstacles at once (numpy and shapely's vectorised functions, STRtree queries for the pairs)
and reports the first obstacle that breaks the first rule broken, with 1-based numbers as a
user counts them in the file. Sizes (areas, widths) are measured in the field's normalised
frame (lower-left corner at 0, longest side 1), so nothing overflows in the accepted range.
Imports only the plain-value checks and the leaves below them.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from planner.geometry import tolerance
from planner.scene.checks import NUMBER, check_bounds, check_numbers, kind_of
from planner.scene.errors import (
    MAX_COORD,
    MAX_VERTICES,
    SceneError,
    fmt_list,
    fmt_point,
)

__all__ = ["check_obstacles", "BATCH"]

def check_obstacles(source: str, bounds: tuple[float, float, float, float],
                    rings: list[Any]) -> tuple[Polygon, ...]:
    """Validate obstacle vertex lists (as decoded from a file: any values) inside ``bounds``
    (simple, non-degenerate, inside the field, pairwise disjoint or sharing edges) and return
    them as counter-clockwise polygons: a scene file's obstacles, and geometry made by the
    program (inflated obstacles, maps)."""
    frame = _Frame(check_bounds(source, list(bounds)))
    obstacles = _obstacles(source, rings, frame)
    _check_disjoint(source, obstacles)
    return obstacles


class _Frame:
    """The field's normalised frame: (p - lower-left corner) / longest side."""

    def __init__(self, bounds: tuple[float, float, float, float]) -> None:
        self.bounds = bounds
        self.origin = np.array(bounds[:2])
        self.size = max(bounds[2] - bounds[0], bounds[3] - bounds[1])
        self.tol = tolerance(bounds)
        self.tol_n = self.tol / self.size

    def norm(self, pts: np.ndarray) -> np.ndarray:
        return (pts - self.origin) / self.size


def _vertex_list(source: str, where: str, raw: Any) -> list:
    """The obstacle's vertex list after the structural checks (count, types)."""
    if not isinstance(raw, list):
        raise SceneError(f"{source}: {where} must be a list of [x, y] vertices, got {kind_of(raw)}")
    if len(raw) < 3:
        raise SceneError(f"{source}: {where} has {len(raw)} vertices, a polygon needs at least 3")
    if len(raw) > MAX_VERTICES:
        raise SceneError(f"{source}: {where} has {len(raw)} vertices, more than the limit of "
                         f"{MAX_VERTICES}")
    if not all(type(v) is list and len(v) == 2 and type(v[0]) in NUMBER
               and type(v[1]) in NUMBER for v in raw):
        for j, v in enumerate(raw, 1):  # slow path: name the bad vertex
            check_numbers(source, f"{where}, vertex {j}", v, 2)
    return raw


def _obstacles(source: str, raw: list, frame: _Frame) -> tuple[Polygon, ...]:
    """Validate every obstacle, rule by rule over all of them at once (numpy and shapely's
    vectorised functions), and report the first obstacle that breaks the first rule broken."""
    if not raw:
        return ()
    rings = [_vertex_list(source, f"obstacle {i}", o) for i, o in enumerate(raw, 1)]
    counts = np.array([len(r) for r in rings])
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    owner = np.repeat(np.arange(len(rings)), counts)
    pts = np.array([v for r in rings for v in r], dtype=float)

    def where(j: int) -> str:
        i = int(owner[j])
        return f"obstacle {i + 1}, vertex {j - offsets[i] + 1}"

    bad = ~(np.isfinite(pts).all(axis=1) & (np.abs(pts) <= MAX_COORD).all(axis=1))
    if bad.any():
        j = int(np.argmax(bad))
        i = int(owner[j])
        check_numbers(source, where(j), raw[i][j - offsets[i]], 2)
    xmin, ymin, xmax, ymax = frame.bounds
    outside = ((pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin)
               | (pts[:, 1] > ymax))
    if outside.any():
        j = int(np.argmax(outside))
        raise SceneError(f"{source}: {where(j)} {fmt_point(pts[j])} lies outside the bounds "
                         f"{fmt_list(frame.bounds)}")
    _check_repeats(source, pts, owner)

    norm_rings = shapely.linearrings(frame.norm(pts), indices=owner)
    hull = shapely.convex_hull(norm_rings)
    flat = 2.0 * shapely.area(hull) <= frame.tol_n * shapely.length(hull)
    if flat.any():
        raise SceneError(f"{source}: obstacle {int(np.argmax(flat)) + 1} has zero area "
                         f"(its vertices are collinear, within the scene's tolerance "
                         f"{frame.tol:g})")
    polys = shapely.polygons(shapely.linearrings(pts, indices=owner))
    valid = shapely.is_valid(polys)
    if not valid.all():
        i = int(np.argmin(valid))
        ring = pts[offsets[i]:offsets[i] + counts[i]]
        raise SceneError(f"{source}: obstacle {i + 1} is not a simple polygon: "
                         f"{_explain(shapely.is_valid_reason(polys[i]), ring, frame)}")
    norm_polys = shapely.polygons(norm_rings)
    # mean width 2 A / P below the tolerance: a sliver the geometry would treat as a line
    sliver = 2.0 * shapely.area(norm_polys) < frame.tol_n * shapely.length(norm_polys)
    if sliver.any():
        raise SceneError(f"{source}: obstacle {int(np.argmax(sliver)) + 1} has zero area (a "
                         f"sliver thinner than the scene's tolerance {frame.tol:g})")
    # Counter-clockwise, keeping the first vertex first (as shapely's orient does).
    order = np.arange(len(pts))
    for i in np.flatnonzero(~shapely.is_ccw(norm_rings)).tolist():
        a, n = int(offsets[i]), int(counts[i])
        order[a + 1:a + n] = order[a + 1:a + n][::-1]
    return tuple(shapely.polygons(shapely.linearrings(pts[order], indices=owner)).tolist())


def _check_repeats(source: str, pts: np.ndarray, owner: np.ndarray) -> None:
    """No vertex may appear twice in one obstacle (exact repeats; -0.0 equals 0.0)."""
    order = np.lexsort((pts[:, 1], pts[:, 0], owner))
    same = ((owner[order][1:] == owner[order][:-1])
            & (pts[order][1:] == pts[order][:-1]).all(axis=1))
    if not same.any():
        return
    i = int(owner[order][1:][same].min())
    seen: dict[tuple[float, float], int] = {}
    ring = pts[owner == i]
    for j, p in enumerate(map(tuple, ring.tolist()), 1):
        first = seen.setdefault(p, j)
        if first != j:
            hint = " (do not repeat the first vertex at the end)" \
                if j == len(ring) and first == 1 else ""
            raise SceneError(f"{source}: obstacle {i + 1}, vertex {j} {fmt_point(p)} repeats "
                             f"vertex {first}{hint}")


_AT = re.compile(r"\[\s*([-+0-9.eE]+|nan|inf)\s+([-+0-9.eE]+|nan|inf)\s*\]")


def _explain(reason: str, pts: np.ndarray, frame: _Frame) -> str:
    """Turn GEOS's ``Self-intersection[x y]`` into the edges (and vertex) that meet there."""
    m = _AT.search(reason)
    if m is None:
        return reason
    at = np.array([float(m.group(1)), float(m.group(2))])
    n = len(pts)
    a, b = frame.norm(pts), frame.norm(np.roll(pts, -1, axis=0))
    q = frame.norm(at)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    dist = np.hypot(*(a + t[:, None] * ab - q).T)
    near = [int(k) for k in np.argsort(dist, kind="stable") if dist[k] <= 10 * frame.tol_n]

    def edge(k: int) -> str:
        return f"{k + 1}-{(k + 1) % n + 1}"

    vdist = np.hypot(*(a - q).T)
    vertex = int(np.argmin(vdist))
    if vdist[vertex] <= 10 * frame.tol_n:
        # a vertex on the ring elsewhere: name it and an edge not incident to it
        incident = {vertex, (vertex - 1) % n}
        others = [k for k in near if k not in incident]
        if others:
            return f"vertex {vertex + 1} {fmt_point(pts[vertex])} touches edge {edge(others[0])}"
        return (f"edges {edge((vertex - 1) % n)} and {edge(vertex)} overlap "
                f"(the boundary folds back at vertex {vertex + 1})")
    for x in near:
        for y in near:
            if x < y and (y - x) % n not in (1, n - 1):
                return f"edge {edge(x)} crosses edge {edge(y)} at {fmt_point(at)}"
    if len(near) >= 2:
        x, y = sorted(near[:2])
        return f"edges {edge(x)} and {edge(y)} overlap near {fmt_point(at)}"
    return reason  # pragma: no cover - GEOS names a point on two edges


BATCH = 32
"""Query geometries per STRtree query. One query of all 10 000 obstacles of a file that repeats
one square returns 10**8 pairs (1.6 GB of indices); batch by batch, in file order, the first
problem stops the scan after a few thousand."""


_CHUNK = 1024
"""Candidate pairs per vectorised predicate call, for the same reason."""


def _pair_chunks(tree: shapely.STRtree, queries: np.ndarray, lower: bool = False
                 ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield (left, right) index arrays of intersecting pairs in (left, right) order, a chunk
    at a time: ``right > left``, or ``right < left`` with ``lower``."""
    for start in range(0, len(queries), BATCH):
        left, right = tree.query(queries[start:start + BATCH], predicate="intersects")
        left = left + start
        keep = right < left if lower else right > left
        left, right = left[keep], right[keep]
        order = np.lexsort((right, left))
        left, right = left[order], right[order]
        for c in range(0, len(left), _CHUNK):
            yield left[c:c + _CHUNK], right[c:c + _CHUNK]


def _check_disjoint(source: str, obstacles: tuple[Polygon, ...]) -> None:
    if len(obstacles) < 2:
        return
    geoms = np.array(obstacles, dtype=object)
    for left, right in _pair_chunks(shapely.STRtree(geoms), geoms):
        overlap = shapely.relate_pattern(geoms[left], geoms[right], "T********")
        for a, b, over in zip(left.tolist(), right.tolist(), overlap.tolist()):
            if over:
                raise SceneError(f"{source}: obstacles {a + 1} and {b + 1} overlap")
            touch = obstacles[a].intersection(obstacles[b])
            points = [g for g in shapely.get_parts(touch) if g.geom_type == "Point"]
            if points:
                pt = points[0]
                raise SceneError(f"{source}: obstacles {a + 1} and {b + 1} touch at the single "
                                 f"point {fmt_point((pt.x, pt.y))}, a zero-width gap: separate "
                                 f"them or let them share an edge")
