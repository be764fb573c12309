"""The MAKLINK free-space model: free link lines, the convex cells they cut, the link graph.

Link lines either come from the scene file (the paper's hand-drawn 20) or are built here:
shortest candidates first (obstacle vertex to obstacle vertex, and vertex to the foot of its
perpendicular on each wall), each kept only if it crosses no obstacle and no kept line; then the
lines that are not needed are pruned, longest first: a line may go if, at both of its ends, no
free angle then exceeds 180 degrees. With every corner of every cell at most 180 degrees (and
no cell wrapping an obstacle, which the same rule excludes) each cell is convex.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from planner.geometry import CLEAR_OF, frozen, tolerance
from planner.scene import Scene, SceneError

_ANGLE_EPS = 1e-9
_NEAREST = 12


@dataclass(frozen=True)
class FreeSpace:
    """The free space of a scene cut into convex cells by link lines.

    ``links[k]`` is link line k+1 (end A = lambda 0, end B = lambda 1); ``cell_links[c]`` the
    0-based links on cell c's boundary; ``link_edges`` the link pairs that share a cell.
    """

    scene: Scene
    links: np.ndarray
    midpoints: np.ndarray
    cells: tuple[Polygon, ...]
    cell_links: tuple[tuple[int, ...], ...]
    link_cells: tuple[tuple[int, ...], ...]
    link_edges: tuple[tuple[int, int], ...]
    automatic: bool

    cell_tree: shapely.STRtree = field(repr=False, compare=False)

    def cells_at(self, point: Sequence[float]) -> tuple[int, ...]:
        """Indices of the cells whose closure holds the point (several on a shared edge)."""
        tol = tolerance(self.scene.bounds)
        hits = self.cell_tree.query(Point(point), predicate="dwithin", distance=tol)
        return tuple(sorted(int(i) for i in hits))


def build_free_space(scene: Scene) -> FreeSpace:
    """Build link lines (or take the scene's), the convex cells and the link adjacency."""
    if scene.links is not None:
        links = np.array(scene.links, dtype=float).reshape(-1, 2, 2)
        automatic = False
    else:
        links = automatic_links(scene)
        automatic = True
    cells = decompose(scene, links)
    bad = _first_non_convex(cells, tolerance(scene.bounds))
    if bad is not None:
        c = cells[bad].representative_point()
        if automatic:  # a bug, not the user's fault: say so plainly
            raise RuntimeError(f"{scene.source}: automatic link lines left a non-convex cell "
                               f"near ({c.x:g}, {c.y:g})")
        raise SceneError(f"{scene.source}: the link lines leave a non-convex free cell near "
                         f"({c.x:g}, {c.y:g}); add a link line there")
    return _assemble(scene, links, cells, automatic)


def check_convex_cells(scene: Scene) -> None:
    """Raise SceneError if the scene's explicit links leave a non-convex cell."""
    build_free_space(scene)


def _assemble(scene: Scene, links: np.ndarray, cells: tuple[Polygon, ...],
              automatic: bool) -> FreeSpace:
    tol = tolerance(scene.bounds)
    mids = links.mean(axis=1) if len(links) else np.zeros((0, 2))
    tree = shapely.STRtree(cells)
    link_cells: list[tuple[int, ...]] = []
    for k, m in enumerate(mids):
        hits = tuple(sorted(int(c) for c in tree.query(Point(m), predicate="dwithin",
                                                           distance=tol)))
        if len(hits) != 2:
            raise SceneError(f"{scene.source}: link {k + 1} does not separate two free cells "
                             f"(it borders {len(hits)})")
        link_cells.append(hits)
    per_cell: list[list[int]] = [[] for _ in cells]
    for k, (a, b) in enumerate(link_cells):
        per_cell[a].append(k)
        per_cell[b].append(k)
    edges = sorted({(i, j) for ks in per_cell for i, j in combinations(sorted(ks), 2)})
    return FreeSpace(scene=scene, links=frozen(links, float), midpoints=frozen(mids, float),
                     cells=cells, cell_links=tuple(tuple(ks) for ks in per_cell),
                     link_cells=tuple(link_cells), link_edges=tuple(edges),
                     automatic=automatic, cell_tree=tree)


def decompose(scene: Scene, links: np.ndarray) -> tuple[Polygon, ...]:
    """The free cells cut by obstacle edges, walls and link lines (shapely polygonize)."""
    lines = [scene.field.exterior] + [o.exterior for o in scene.obstacles]
    lines += [LineString(seg) for seg in links]
    noded = shapely.unary_union(lines)
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(noded)))
    obstacles = shapely.unary_union(scene.obstacles) if scene.obstacles else None
    cells = []
    for f in faces:
        if obstacles is not None and obstacles.covers(f.representative_point()):
            continue
        cells.append(shapely.normalize(f))
    cells.sort(key=lambda c: (round(c.centroid.y, 9), round(c.centroid.x, 9)))
    return tuple(cells)


def _first_non_convex(cells: Sequence[Polygon], tol: float) -> int | None:
    for i, c in enumerate(cells):
        if len(c.interiors) or c.convex_hull.area - c.area > max(tol * c.length, 1e-12 * c.area):
            return i
    return None


# --- automatic link lines -------------------------------------------------------------------

def automatic_links(scene: Scene) -> np.ndarray:
    """Free link lines for any valid scene, in a deterministic order (shortest first)."""
    tol = tolerance(scene.bounds)
    verts = _vertices(scene)
    if len(verts) == 0:
        return np.zeros((0, 2, 2))
    corners = _Corners(scene, verts, tol)
    cands = _candidates(scene, verts, _NEAREST, tol)
    maximal = _greedy(cands, tol)
    kept = _prune(maximal, corners)
    missing = corners.violations(kept)
    if missing:
        # The nearest-neighbour shortlist missed a needed line: widen it for those vertices
        # and carry on from the same maximal set (it stays free of crossings).
        extra = _candidates(scene, verts, len(verts), tol, only=missing)
        kept = _prune(_greedy(extra, tol, kept=maximal), corners)
    order = np.lexsort((kept[:, 0, 1], kept[:, 0, 0], np.hypot(*(kept[:, 1] - kept[:, 0]).T)))
    return kept[order]


def _vertices(scene: Scene) -> np.ndarray:
    pts = [np.asarray(o.exterior.coords[:-1]) for o in scene.obstacles]
    return np.unique(np.concatenate(pts), axis=0) if pts else np.zeros((0, 2))


def _candidates(scene: Scene, verts: np.ndarray, nearest: int, tol: float,
                only: Sequence[int] | None = None) -> np.ndarray:
    """Free candidate segments, sorted by length: vertex-vertex pairs and vertex-wall feet."""
    n = len(verts)
    src = np.arange(n) if only is None else np.asarray(sorted(only))
    d = np.hypot(*(verts[src, None, :] - verts[None, :, :]).transpose(2, 0, 1))
    k = min(nearest + 1, n)
    near = np.argpartition(d, k - 1, axis=1)[:, :k]
    pairs = {(min(int(a), int(b)), max(int(a), int(b)))
             for a, row in zip(src, near) for b in row if a != b}
    segs = [(verts[a], verts[b]) for a, b in sorted(pairs)]
    xmin, ymin, xmax, ymax = scene.bounds
    for i in src:
        x, y = verts[i]
        for foot in ((xmin, y), (xmax, y), (x, ymin), (x, ymax)):
            if math.dist((x, y), foot) > tol:
                segs.append((verts[i], np.array(foot)))
    if not segs:
        return np.zeros((0, 2, 2))
    arr = np.array(segs, dtype=float)
    arr = arr[_free(scene, arr, tol)]
    lengths = np.hypot(*(arr[:, 1] - arr[:, 0]).T)
    return arr[np.argsort(lengths, kind="stable")]


def _free(scene: Scene, segs: np.ndarray, tol: float) -> np.ndarray:
    """Mask of segments whose interior misses every obstacle and does not run along a wall."""
    xmin, ymin, xmax, ymax = scene.bounds
    a, b = segs[:, 0], segs[:, 1]
    on_wall = ((np.abs(a[:, 0] - xmin) <= tol) & (np.abs(b[:, 0] - xmin) <= tol)) | \
              ((np.abs(a[:, 0] - xmax) <= tol) & (np.abs(b[:, 0] - xmax) <= tol)) | \
              ((np.abs(a[:, 1] - ymin) <= tol) & (np.abs(b[:, 1] - ymin) <= tol)) | \
              ((np.abs(a[:, 1] - ymax) <= tol) & (np.abs(b[:, 1] - ymax) <= tol))
    ok = ~on_wall & (np.hypot(*(b - a).T) > tol)
    if not scene.obstacles:
        return ok
    lines = shapely.linestrings(segs)
    obst = np.array(scene.obstacles, dtype=object)
    si, oi = shapely.STRtree(obst).query(lines, predicate="intersects")
    clear = shapely.relate_pattern(lines[si], obst[oi], CLEAR_OF)
    ok[si[~clear]] = False
    return ok


def _greedy(cands: np.ndarray, tol: float, kept: np.ndarray | None = None) -> np.ndarray:
    """Keep candidates in order unless they cross an already kept segment.

    A uniform grid over segment bounding boxes keeps each test local, so the loop costs
    about the number of nearby kept lines per candidate, not all of them.
    """
    grid = _SegmentGrid(cands, tol)
    out: list[tuple[float, float, float, float]] = []
    for seg in ([] if kept is None else kept.tolist()):
        grid.add(len(out), seg)
        out.append(tuple(seg[0] + seg[1]))
    for seg in cands.tolist():
        p = (seg[0][0], seg[0][1], seg[1][0], seg[1][1])
        if any(_conflict(p, out[j], tol) for j in grid.near(p)):
            continue
        grid.add(len(out), seg)
        out.append(p)
    return np.array(out, dtype=float).reshape(-1, 2, 2)


class _SegmentGrid:
    """Buckets of segment indices by the grid cells their bounding boxes cover."""

    def __init__(self, segs: np.ndarray, tol: float) -> None:
        if len(segs):
            lo = segs.reshape(-1, 2).min(axis=0)
            hi = segs.reshape(-1, 2).max(axis=0)
            med = float(np.median(np.hypot(*(segs[:, 1] - segs[:, 0]).T)))
        else:
            lo, hi, med = np.zeros(2), np.ones(2), 1.0
        self.x0, self.y0 = float(lo[0]), float(lo[1])
        self.size = max(med, float(max(hi - lo)) / 256, tol * 1e3, 1e-300)
        self.pad = tol * 10
        self.cells: dict[tuple[int, int], list[int]] = {}

    def _span(self, p: Sequence[float]) -> tuple[range, range]:
        x0, y0, x1, y1 = p
        pad, sz = self.pad, self.size
        ix = range(int((min(x0, x1) - pad - self.x0) // sz), int((max(x0, x1) + pad - self.x0)
                                                                 // sz) + 1)
        iy = range(int((min(y0, y1) - pad - self.y0) // sz), int((max(y0, y1) + pad - self.y0)
                                                                 // sz) + 1)
        return ix, iy

    def add(self, k: int, seg: Sequence[Sequence[float]]) -> None:
        ix, iy = self._span((seg[0][0], seg[0][1], seg[1][0], seg[1][1]))
        for i in ix:
            for j in iy:
                self.cells.setdefault((i, j), []).append(k)

    def near(self, p: Sequence[float]) -> set[int]:
        ix, iy = self._span(p)
        found: set[int] = set()
        for i in ix:
            for j in iy:
                found.update(self.cells.get((i, j), ()))
        return found


def _conflict(s1: Sequence[float], s2: Sequence[float], tol: float) -> bool:
    """True if two segments meet anywhere but at an endpoint shared by both."""
    px, py, qx, qy = s1
    ax, ay, bx, by = s2
    rx, ry = qx - px, qy - py
    sx, sy = bx - ax, by - ay
    len_r = math.hypot(rx, ry)
    len_s = math.hypot(sx, sy)
    d1 = sx * (py - ay) - sy * (px - ax)
    d2 = sx * (qy - ay) - sy * (qx - ax)
    d3 = rx * (ay - py) - ry * (ax - px)
    d4 = rx * (by - py) - ry * (bx - px)
    e_s = tol * len_s * 10
    e_r = tol * len_r * 10
    if ((d1 > e_s and d2 < -e_s) or (d1 < -e_s and d2 > e_s)) and \
            ((d3 > e_r and d4 < -e_r) or (d3 < -e_r and d4 > e_r)):
        return True

    def inside(x: float, y: float, ox: float, oy: float, vx: float, vy: float, length: float,
               dist: float, eps: float) -> bool:
        if abs(dist) > eps or length <= 0:
            return False
        t = ((x - ox) * vx + (y - oy) * vy) / (length * length)
        margin = tol / length * 10
        return margin < t < 1 - margin

    return (inside(px, py, ax, ay, sx, sy, len_s, d1, e_s)
            or inside(qx, qy, ax, ay, sx, sy, len_s, d2, e_s)
            or inside(ax, ay, px, py, rx, ry, len_r, d3, e_r)
            or inside(bx, by, px, py, rx, ry, len_r, d4, e_r))


class _Corners:
    """The free sectors around every point where a link can end, for the 180-degree rule."""

    def __init__(self, scene: Scene, verts: np.ndarray, tol: float) -> None:
        self.scene = scene
        self.tol = tol
        self.verts = verts
        self.index = {tuple(v): i for i, v in enumerate(verts.tolist())}
        self._sectors: dict[tuple[float, float], list[tuple[float, float]]] = {}
        self._obstacles = shapely.STRtree(scene.obstacles) if scene.obstacles else None
        self._union = shapely.unary_union(scene.obstacles) if scene.obstacles else None
        self._field = box(*scene.bounds)

    def sectors(self, p: tuple[float, float]) -> list[tuple[float, float]]:
        """Free angular sectors (start angle, width) at p between fixed boundary rays."""
        if p in self._sectors:
            return self._sectors[p]
        angles, reach = self._fixed_rays(p)
        out: list[tuple[float, float]] = []
        if not angles:
            out = [(0.0, 2 * math.pi)]
        else:
            angles = sorted(angles)
            for i, a0 in enumerate(angles):
                a1 = angles[(i + 1) % len(angles)]
                width = (a1 - a0) % (2 * math.pi)
                if len(angles) == 1:
                    width = 2 * math.pi
                if width <= _ANGLE_EPS:
                    continue
                if self._is_free(p, a0 + width / 2, reach):
                    out.append((a0, width))
        self._sectors[p] = out
        return out

    def _fixed_rays(self, p: tuple[float, float]) -> tuple[list[float], float]:
        """Directions of the obstacle edges and walls leaving p, and the shortest such edge."""
        tol = self.tol
        rays: list[float] = []
        xmin, ymin, xmax, ymax = self.scene.bounds
        reach = max(xmax - xmin, ymax - ymin)
        pt = Point(p)
        if self._obstacles is not None:
            for oi in self._obstacles.query(pt, predicate="dwithin", distance=tol):
                coords = np.asarray(self.scene.obstacles[int(oi)].exterior.coords)
                for a, b in zip(coords[:-1], coords[1:]):
                    seg_d = LineString([a, b]).distance(pt)
                    if seg_d > tol:
                        continue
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

    def _is_free(self, p: tuple[float, float], angle: float, reach: float) -> bool:
        # Probe just off p along the sector's bisector, well short of the nearest feature.
        xmin, ymin, xmax, ymax = self.scene.bounds
        r = min(1e-4 * max(xmax - xmin, ymax - ymin), 0.1 * reach)
        q = Point(p[0] + r * math.cos(angle), p[1] + r * math.sin(angle))
        if not self._field.contains(q):
            return False
        return self._union is None or not self._union.contains(q)

    def ok(self, p: tuple[float, float], link_angles: Sequence[float]) -> bool:
        """True if the links at p leave no free sub-sector wider than 180 degrees."""
        for a0, width in self.sectors(p):
            cuts = sorted(((a - a0) % (2 * math.pi)) for a in link_angles)
            cuts = [c for c in cuts if _ANGLE_EPS < c < width - _ANGLE_EPS]
            prev = 0.0
            for c in cuts + [width]:
                if c - prev > math.pi + 1e-7:
                    return False
                prev = c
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
    for k, (a, b) in enumerate(links.tolist()):
        at.setdefault(tuple(a), {})[k] = math.atan2(b[1] - a[1], b[0] - a[0])
        at.setdefault(tuple(b), {})[k] = math.atan2(a[1] - b[1], a[0] - b[0])
    return at


def _prune(links: np.ndarray, corners: _Corners) -> np.ndarray:
    """Drop links, longest first, while every end keeps all free angles within 180 degrees."""
    if len(links) == 0:
        return links
    lengths = np.hypot(*(links[:, 1] - links[:, 0]).T)
    alive = np.ones(len(links), dtype=bool)
    ends = [(tuple(a), tuple(b)) for a, b in links.tolist()]
    at = _angles_at(links)
    for k in np.argsort(-lengths, kind="stable"):
        a, b = ends[k]
        rest_a = [ang for j, ang in at[a].items() if j != k]
        rest_b = [ang for j, ang in at[b].items() if j != k]
        if corners.ok(a, rest_a) and corners.ok(b, rest_b):
            alive[k] = False
            del at[a][k]
            del at[b][k]
    return links[alive]
