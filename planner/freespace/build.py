"""The MAKLINK free-space model: free link lines, the convex cells they cut, the link graph.

Link lines either come from the scene file (the paper's hand-drawn 20) or are built here:
shortest candidates first (obstacle vertex to obstacle vertex, and vertex to the foot of its
perpendicular on each wall), each kept only if it crosses no obstacle and no kept line; then the
lines that are not needed are pruned, longest first: a line may go if, at both of its ends, no
free angle then exceeds 180 degrees. With every corner of every cell at most 180 degrees (and
no cell wrapping an obstacle, which the same rule excludes) each cell is convex.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from planner.freespace.cells import decompose, decompose_again
from planner.freespace.frame import LocalScene, local_scene
from planner.freespace.linkmemo import R0, LinkMemo, segment_keys
from planner.geometry import CLEAR_OF_T, frozen, split_polygons
from planner.scene.errors import SceneError
from planner.scene.model import Scene

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

_ANGLE_EPS = 1e-9
_NEAREST = 12


@dataclass(frozen=True)
class FreeSpace:
    """The free space of a scene cut into convex cells by link lines.

    ``links[k]`` is link line k+1 (end A = lambda 0, end B = lambda 1); ``cell_links[c]`` the
    0-based links on cell c's boundary; ``link_edges`` the link pairs that share a cell. All in
    world coordinates; ``local`` holds the scene in the normalised frame it was built in.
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
    local: LocalScene = field(repr=False, compare=False)
    # The automatic link build's local answers, for an edited copy of the scene
    # (``build_free_space(edited, base=this)``); None for the file's own links.
    memo: LinkMemo | None = field(default=None, repr=False, compare=False)

    def cells_at(self, point: Sequence[float]) -> tuple[int, ...]:
        """Indices of the cells whose closure holds the point (several on a shared edge)."""
        q = self.local.frame.local(point)
        hits = self.cell_tree.query(Point(q), predicate="dwithin", distance=self.local.tol)
        return tuple(sorted(int(i) for i in hits))


def build_free_space(scene: Scene, base: FreeSpace | None = None) -> FreeSpace:
    """Build link lines (or take the scene's), the convex cells and the link adjacency.

    The work happens in the scene's normalised frame (``planner.freespace.frame``), where too-narrow
    gaps are closed; the results are mapped back to world coordinates. ``base``, the free
    space of a scene this one was edited from, lends the answers its edit cannot have changed
    (``planner.freespace.linkmemo``): the result is the same as without it, only faster.
    """
    loc = local_scene(scene)
    ls = loc.scene
    memo = None
    if ls.links is not None:
        links = np.array(ls.links, dtype=float).reshape(-1, 2, 2)
        automatic = False
    else:
        if base is not None and base.memo is not None:
            memo = base.memo.reuse(loc)
        memo = memo if memo is not None else LinkMemo(loc)
        links = automatic_links(loc, memo)
        automatic = True
    if memo is not None and memo.base_cells is not None:
        cells = decompose_again(ls, links, memo.base_cells, memo.changed, loc.tol)
    else:
        cells = decompose(ls, links)
    if memo is not None:
        memo.cells = (np.array(links), cells)
    bad = _first_non_convex(cells, loc.tol)
    if bad is not None:
        x, y = loc.frame.world(cells[bad].representative_point().coords[0])
        if automatic:  # a bug, not the user's fault: say so plainly
            raise RuntimeError(f"{scene.source}: automatic link lines left a non-convex cell "
                               f"near ({x:g}, {y:g})")
        raise SceneError(f"{scene.source}: the link lines leave a non-convex free cell near "
                         f"({x:g}, {y:g}); add a link line there")
    return _assemble(scene, loc, links, cells, automatic, memo)


def _world_links(scene: Scene, loc: LocalScene, links: np.ndarray) -> np.ndarray:
    """Local link lines in world coordinates, ends exactly on the file's vertices and walls."""
    if scene.links is not None:
        return np.array(scene.links, dtype=float).reshape(-1, 2, 2)
    out = loc.frame.world(links)
    # Every obstacle vertex, local -> world (a later obstacle's wins a tie, as before).
    exact: dict[tuple[float, float], tuple[float, float]] = {}
    if scene.obstacles:
        w = _ring_points(scene.obstacles, holes=False)
        exact = dict(zip(map(tuple, loc.frame.local(w).tolist()), map(tuple, w.tolist())))
    flat = out.reshape(-1, 2)
    for i, q in enumerate(links.reshape(-1, 2).tolist()):
        hit = exact.get(tuple(q))
        if hit is not None:
            flat[i] = hit
    xmin, ymin, xmax, ymax = scene.bounds
    lx, ly = links.reshape(-1, 2).T
    lb = loc.scene.bounds
    flat[lx == lb[0], 0], flat[lx == lb[2], 0] = xmin, xmax
    flat[ly == lb[1], 1], flat[ly == lb[3], 1] = ymin, ymax
    return flat.reshape(-1, 2, 2)


def _assemble(scene: Scene, loc: LocalScene, links: np.ndarray, cells: tuple[Polygon, ...],
              automatic: bool, memo: LinkMemo | None = None) -> FreeSpace:
    tol = loc.tol
    mids = links.mean(axis=1) if len(links) else np.zeros((0, 2))
    tree = shapely.STRtree(cells)
    mi, ci = tree.query(shapely.points(mids), predicate="dwithin", distance=tol) \
        if len(mids) else (np.zeros(0, int), np.zeros(0, int))
    found: list[list[int]] = [[] for _ in range(len(links))]
    for m, c in sorted(zip(mi.tolist(), ci.tolist())):
        found[m].append(c)
    link_cells: list[tuple[int, ...]] = []
    for k, hits in enumerate(found):
        if len(hits) != 2:
            raise SceneError(f"{scene.source}: link {k + 1} does not separate two free cells "
                             f"(it borders {len(hits)})")
        link_cells.append(tuple(hits))
    per_cell: list[list[int]] = [[] for _ in cells]
    for k, (a, b) in enumerate(link_cells):
        per_cell[a].append(k)
        per_cell[b].append(k)
    edges = sorted({(i, j) for ks in per_cell for i, j in combinations(sorted(ks), 2)})
    world = _world_links(scene, loc, links)
    wmids = world.mean(axis=1) if len(world) else np.zeros((0, 2))
    wcells = tuple(loc.frame.world_geom(np.array(cells, dtype=object)).tolist()) \
        if cells else ()
    return FreeSpace(scene=scene, links=frozen(world, float), midpoints=frozen(wmids, float),
                     cells=wcells, cell_links=tuple(tuple(ks) for ks in per_cell),
                     link_cells=tuple(link_cells), link_edges=tuple(edges),
                     automatic=automatic, cell_tree=tree, local=loc, memo=memo)


def _rings(poly: Polygon) -> list:
    """The exterior and interior rings (a bridged group of obstacles may enclose a hole)."""
    return [poly.exterior, *poly.interiors]


def _ring_coords(polys: Sequence[Polygon], holes: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Every ring's closed coordinates (polygon by polygon, its exterior and then its holes,
    as ``_rings`` lists them; only exteriors without ``holes``) in one array, and a mask of
    the rows that close a ring (one vectorised call: a ring's ``coords`` costs ~10 us)."""
    if not len(polys):
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    arr = np.asarray(polys, dtype=object)
    rings = shapely.get_rings(arr) if holes else shapely.get_exterior_ring(arr)
    xy = shapely.get_coordinates(rings)
    closing = np.zeros(len(xy), dtype=bool)
    closing[np.cumsum(shapely.get_num_coordinates(rings)) - 1] = True
    return xy, closing


def _ring_points(polys: Sequence[Polygon], holes: bool = True) -> np.ndarray:
    """The rings' vertices, closing points dropped (k, 2)."""
    xy, closing = _ring_coords(polys, holes)
    return xy[~closing]


def _ring_edges(polys: Sequence[Polygon]) -> np.ndarray:
    """Every ring's edges (k, 2, 2), in ring order."""
    xy, closing = _ring_coords(polys)
    start = np.flatnonzero(~closing)
    return np.stack([xy[start], xy[start + 1]], axis=1) if len(start) else np.zeros((0, 2, 2))


def _first_non_convex(cells: Sequence[Polygon], tol: float) -> int | None:
    """The first cell with a hole or a dent deeper than tol (a vertex that far inside its
    convex hull), or None.

    A depth, not an area: a narrow notch of small area but many tol deep is not convex, and
    the 180-degree rule that builds the links bounds the depth of what it lets through.
    """
    if not cells:
        return None
    arr = np.array(cells, dtype=object)
    hulls = shapely.convex_hull(arr)
    bad = shapely.get_num_interior_rings(arr) > 0
    dented = np.flatnonzero(~bad & (shapely.area(hulls) > shapely.area(arr)))
    if len(dented):
        # Every hull vertex is a cell vertex: the discrete Hausdorff distance is the depth.
        depth = shapely.hausdorff_distance(shapely.get_exterior_ring(arr[dented]),
                                           shapely.boundary(hulls[dented]))
        bad[dented[depth > tol]] = True
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None


# --- automatic link lines -------------------------------------------------------------------

def automatic_links(loc: LocalScene, memo: LinkMemo | None = None) -> np.ndarray:
    """Free link lines for a scene (in its local frame), deterministic order, shortest first.

    ``memo`` (a nearby scene's answers, ``LinkMemo.reuse``) supplies the local predicates it
    still holds; the answers computed here are added to it. The result does not depend on it.
    """
    scene, tol = loc.scene, loc.tol
    verts = _vertices(scene)
    if len(verts) == 0:
        return np.zeros((0, 2, 2))
    # scipy.spatial costs ~0.2-0.4 s to import: only scenes with automatic links pay for it
    from scipy.spatial import cKDTree

    corners = _Corners(scene, verts, tol, memo)
    corners.prepare([tuple(v) for v in verts.tolist()])
    tree = cKDTree(verts)
    obstacles = _Obstacles(scene, loc, verts, memo)
    cands = _candidates(scene, verts, tree, _NEAREST, tol, obstacles)
    maximal = _greedy(cands, tol, memo=memo)
    kept = _prune(maximal, corners, memo, 0)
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
        kept = _prune(maximal, corners, memo, rounds)
        missing = corners.violations(kept)
    order = np.lexsort((_key(kept[:, 0, 1]), _key(kept[:, 0, 0]),
                        _key(np.hypot(*(kept[:, 1] - kept[:, 0]).T))))
    return kept[order]


def _key(values: np.ndarray) -> np.ndarray:
    """Lengths or coordinates (local frame, within [0, 1]) rounded for ordering, so that
    values equal but for rounding (equal edges of a grid scene, say) tie the same way in a
    scaled or shifted copy of the scene."""
    return np.round(values, 9)


def _vertices(scene: Scene) -> np.ndarray:
    xy = _ring_points(scene.obstacles)
    return np.unique(xy, axis=0) if len(xy) else np.zeros((0, 2))


def _candidates(scene: Scene, verts: np.ndarray, tree: cKDTree, nearest: int, tol: float,
                obstacles: _Obstacles, only: Sequence[int] | None = None) -> np.ndarray:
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
    return arr[np.argsort(_key(lengths), kind="stable")]


class _Wedges:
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


class _Obstacles:
    """The scene's obstacles prepared for many segment tests: small pieces in a tree, and a
    copy shrunk by tol for a cheap first rejection (made on first use, for a big batch)."""

    BIG = 2048
    """Batches at least this big first go through the raster and the shrunk copy."""

    def __init__(self, scene: Scene, loc: LocalScene, verts: np.ndarray,
                 memo: LinkMemo | None = None) -> None:
        self.wedges = _Wedges(scene, verts)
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


def _free(scene: Scene, segs: np.ndarray, tol: float, obstacles: _Obstacles) -> np.ndarray:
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


class _Corners:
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
        self._edges = _ring_edges(scene.obstacles)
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


def _prune(links: np.ndarray, corners: _Corners, memo: LinkMemo | None = None,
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
    order = np.argsort(-_key(lengths), kind="stable")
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
                 corners: _Corners, memo: LinkMemo, base: tuple) -> np.ndarray | None:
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
