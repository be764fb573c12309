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
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from planner.geometry import CLEAR_OF, tolerance
from planner.scene import Scene, SceneError

_ANGLE_EPS = 1e-9
_NEAREST = 24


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

    def cells_at(self, point: Sequence[float]) -> tuple[int, ...]:
        """Indices of the cells whose closure holds the point (several on a shared edge)."""
        tol = tolerance(self.scene.bounds)
        hits = _cell_tree(self).query(Point(point), predicate="dwithin", distance=tol)
        return tuple(sorted(int(i) for i in hits))


_TREES: dict[int, shapely.STRtree] = {}


def _cell_tree(fs: FreeSpace) -> shapely.STRtree:
    tree = _TREES.get(id(fs))
    if tree is None or tree.geometries.size != len(fs.cells):
        tree = shapely.STRtree(fs.cells)
        _TREES[id(fs)] = tree
    return tree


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
    return FreeSpace(scene=scene, links=_frozen(links), midpoints=_frozen(mids),
                     cells=cells, cell_links=tuple(tuple(ks) for ks in per_cell),
                     link_cells=tuple(link_cells), link_edges=tuple(edges),
                     automatic=automatic)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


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
    kept = _greedy(cands, tol)
    kept = _prune(kept, corners)
    missing = corners.violations(kept)
    if missing:
        # The nearest-neighbour shortlist missed a needed line: widen it for those vertices.
        extra = _candidates(scene, verts, len(verts), tol, only=missing)
        kept = _prune(_greedy(np.concatenate([cands, extra]), tol), corners)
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


def _greedy(cands: np.ndarray, tol: float) -> np.ndarray:
    """Keep candidates in order unless they cross an already kept segment."""
    kept = np.zeros((len(cands), 2, 2))
    n = 0
    for seg in cands:
        if n == 0 or not _conflicts(seg, kept[:n], tol).any():
            kept[n] = seg
            n += 1
    return kept[:n].copy()


def _conflicts(seg: np.ndarray, others: np.ndarray, tol: float) -> np.ndarray:
    """Mask of ``others`` whose contact with ``seg`` is more than a shared endpoint."""
    p, q = seg
    a, b = others[:, 0], others[:, 1]
    r = q - p
    s = b - a
    len_r = math.hypot(*r)
    len_s = np.hypot(s[:, 0], s[:, 1])

    def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    d1 = cross(s, p - a)
    d2 = cross(s, q - a)
    d3 = cross(r, a - p)
    d4 = cross(r, b - p)
    e_s = tol * np.maximum(len_s, 1.0) * 10
    e_r = tol * max(len_r, 1.0) * 10
    proper = (((d1 > e_s) & (d2 < -e_s)) | ((d1 < -e_s) & (d2 > e_s))) & \
             (((d3 > e_r) & (d4 < -e_r)) | ((d3 < -e_r) & (d4 > e_r)))

    def strictly_inside(pt: np.ndarray, base: np.ndarray, vec: np.ndarray, length: np.ndarray,
                        dist: np.ndarray, eps: np.ndarray) -> np.ndarray:
        t = np.sum((pt - base) * vec, axis=-1) / np.maximum(length, 1e-300) ** 2
        margin = tol / np.maximum(length, 1e-300) * 10
        return (np.abs(dist) <= eps) & (t > margin) & (t < 1 - margin)

    touch = strictly_inside(p, a, s, len_s, d1, e_s) | strictly_inside(q, a, s, len_s, d2, e_s) \
        | strictly_inside(a, p, r, np.full(len(a), len_r), d3, np.full(len(a), e_r)) \
        | strictly_inside(b, p, r, np.full(len(a), len_r), d4, np.full(len(a), e_r))
    return proper | touch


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
        angles = self._fixed_rays(p)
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
                if self._is_free(p, a0 + width / 2):
                    out.append((a0, width))
        self._sectors[p] = out
        return out

    def _fixed_rays(self, p: tuple[float, float]) -> list[float]:
        tol = self.tol
        rays: list[float] = []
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
        xmin, ymin, xmax, ymax = self.scene.bounds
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
        return uniq

    def _is_free(self, p: tuple[float, float], angle: float) -> bool:
        r = max(self.tol * 1e4, 1e-7 * (self.scene.bounds[2] - self.scene.bounds[0]))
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
            if not self.ok(tuple(v), at.get(tuple(v), [])):
                bad.append(i)
        return bad


def _angles_at(links: np.ndarray) -> dict[tuple[float, float], list[float]]:
    at: dict[tuple[float, float], list[float]] = {}
    for a, b in links.tolist():
        at.setdefault(tuple(a), []).append(math.atan2(b[1] - a[1], b[0] - a[0]))
        at.setdefault(tuple(b), []).append(math.atan2(a[1] - b[1], a[0] - b[0]))
    return at


def _prune(links: np.ndarray, corners: _Corners) -> np.ndarray:
    """Drop links, longest first, while every end keeps all free angles within 180 degrees."""
    if len(links) == 0:
        return links
    lengths = np.hypot(*(links[:, 1] - links[:, 0]).T)
    alive = np.ones(len(links), dtype=bool)
    ends = [(tuple(a), tuple(b)) for a, b in links.tolist()]
    at: dict[tuple[float, float], dict[int, float]] = {}
    for k, (a, b) in enumerate(ends):
        at.setdefault(a, {})[k] = math.atan2(b[1] - a[1], b[0] - a[0])
        at.setdefault(b, {})[k] = math.atan2(a[1] - b[1], a[0] - b[0])
    for k in np.argsort(-lengths, kind="stable"):
        a, b = ends[k]
        rest_a = [ang for j, ang in at[a].items() if j != k]
        rest_b = [ang for j, ang in at[b].items() if j != k]
        if corners.ok(a, rest_a) and corners.ok(b, rest_b):
            alive[k] = False
            del at[a][k]
            del at[b][k]
    return links[alive]
