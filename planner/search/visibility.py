"""The global optimum: the shortest collision-free path among the obstacles.

Dijkstra (A*) over the visibility graph of S, T and the obstacles' convex corners (only those
can be turning points).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from planner.freespace.frame import Frame, local_scene
from planner.geometry import frozen, split_polygons
from planner.scene.model import Scene
from planner.search.optimum import Optimum


class VisibilityGraph:
    """Convex obstacle corners of a scene and, on demand, the tangent free segments between.

    Built in the scene's normalised frame (``planner.freespace.frame``: too-narrow gaps closed) and
    answered in world coordinates (``corners``, ``edges``). ``blockers`` are the obstacles
    merged with slabs outside the field wherever an obstacle's edge lies on a wall, so that a
    segment running along the wall there counts as blocked. Which corners a corner sees is
    worked out when a search first needs it, only for the candidates that search can use,
    and remembered (sparse: sorted index arrays per corner, never an n x n matrix).
    """

    def __init__(self, scene: Scene) -> None:
        loc = local_scene(scene)
        self.frame = loc.frame
        self.tol = loc.tol
        ls = loc.scene
        union = shapely.unary_union([*ls.obstacles, *_wall_slabs(ls)])
        self.blockers: tuple[Polygon, ...] = (
            tuple(shapely.get_parts(union)) if not union.is_empty else ())
        # Visibility is tested against small pieces of the blockers (a segment against a
        # 3000-vertex polygon costs 3000 vertices; against a 32-vertex piece, 32).
        self.pieces, self._cuts = split_polygons(self.blockers, 32)
        shapely.prepare(np.array(self.pieces, dtype=object))
        self.tree = shapely.STRtree(self.pieces)
        self._whole = shapely.STRtree(self.blockers)
        # The obstacles shrunk by tol and their raster (shared with the free-space build): a
        # sample point of a segment inside them is inside a blocker beyond rounding, so the
        # segment is blocked (S on an edge stays free).
        self._core = loc.shrunk()
        self._raster = loc.raster()
        # Where an obstacle touches a wall at a single point the gap has zero width: no path
        # may run through it (and no shortest path turns at a wall point).
        self.pinches = _wall_pinches(ls)
        corners, self.prev, self.next, self.owner = _convex_corners(self.blockers, ls.field,
                                                                    self.tol)
        self.pocket, self._hulls = _pocket_corners(self.blockers, corners, self.owner,
                                                   self._whole)
        self._hull_tree = shapely.STRtree(self._hulls)
        self.local_corners = frozen(corners, float)
        self.corners = frozen(self.frame.world(corners).reshape(-1, 2), float)
        self._checked: dict[int, np.ndarray] = {}
        self._visible: dict[int, np.ndarray] = {}
        self._edges: np.ndarray | None = None

    def candidates(self, i: int, among: np.ndarray | None = None) -> np.ndarray:
        """Indices of the corners j (of ``among``, a mask, if given) such that the line i - j
        is tangent at both ends (a shortest path may use it); visibility is still to test."""
        c = self.local_corners
        idx = np.flatnonzero(among) if among is not None else np.arange(len(c))
        idx = idx[idx != i]
        n = len(idx)
        u = np.broadcast_to(c[i], (n, 2))
        cand = _tangent(u, c[idx], np.broadcast_to(self.prev[i], (n, 2)),
                        np.broadcast_to(self.next[i], (n, 2))) & \
            _tangent(c[idx], u, self.prev[idx], self.next[idx])
        return idx[cand]

    def neighbours(self, i: int, among: np.ndarray | None = None) -> np.ndarray:
        """Corners visible from corner i along lines tangent at both ends.

        ``among`` (a mask over the corners) limits the work to the corners a search can still
        use; the answer then holds at least the visible ones among them.
        """
        idx = self.candidates(i, among)
        done = self._checked.get(i)
        todo = idx if done is None else np.setdiff1d(idx, done, assume_unique=True)
        if len(todo):
            c = self.local_corners
            ok = self._clear(np.stack([np.broadcast_to(c[i], (len(todo), 2)), c[todo]], axis=1))
            self._checked[i] = todo if done is None else np.union1d(done, todo)
            seen = self._visible.get(i)
            self._visible[i] = todo[ok] if seen is None else np.union1d(seen, todo[ok])
        return self._visible.get(i, np.zeros(0, dtype=int))

    @property
    def edges(self) -> np.ndarray:
        """Every corner-to-corner edge (i < j) of the reduced visibility graph."""
        if self._edges is None:
            pairs = [(i, int(j)) for i in range(len(self.corners)) for j in self.neighbours(i)
                     if i < j]
            self._edges = np.array(pairs, dtype=int).reshape(-1, 2)
        return self._edges

    def _clear(self, segs: np.ndarray,
               ends: tuple[Sequence[Polygon], Sequence[Polygon]] | None = None) -> np.ndarray:
        """Local segments that miss every blocker's interior and every wall pinch point.

        ``ends``: the (pieces, blockers) with S and T snapped in (``snapped_blockers``).
        """
        pieces, whole = ends if ends is not None else (self.pieces, self.blockers)
        ok = np.ones(len(segs), dtype=bool)
        if self._core is not None and len(segs):
            # Cheap first: a sample point deep inside a blocker blocks the segment (most long
            # candidates in a crowded scene go that way): the raster's full cells, then a few
            # points against the blockers shrunk by tol. The rest get the exact test.
            ok &= ~self._raster.blocked(segs)
            for f in (0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875):
                idx = np.flatnonzero(ok)
                xy = segs[idx, 0] + f * (segs[idx, 1] - segs[idx, 0])
                ok[idx] = ~shapely.contains_xy(self._core, xy[:, 0], xy[:, 1])
        rest = np.flatnonzero(ok)
        ok[rest] = _visible(segs[rest], pieces, self.tree)
        if len(self.pieces) > len(self.blockers):
            # A cut adds a vertex on an edge, rounded: a segment along that edge may then dip
            # 1e-17 into a piece. What the pieces block is confirmed on the whole blockers.
            blocked = rest[~ok[rest]]
            if len(blocked):
                ok[blocked] = _visible(segs[blocked], whole, self._whole)
        # A segment lying exactly on a cut between two pieces meets neither piece's interior:
        # those (rare: both ends on the cut line) are tested against the whole blockers.
        on_cut = np.zeros(len(segs), dtype=bool)
        for axis, values in enumerate(self._cuts):
            if values:
                same = segs[:, 0, axis] == segs[:, 1, axis]
                on_cut |= same & np.isin(segs[:, 0, axis], list(values))
        on_cut &= ok
        if on_cut.any():
            ok[on_cut] &= _visible(segs[on_cut], self.blockers, self._whole)
        for p in self.pinches:
            ok &= ~_passes_through(segs, p, self.tol)
        return ok

    def active_corners(self, points: Sequence[np.ndarray]) -> np.ndarray:
        """Mask of the corners a query from/to ``points`` can turn at (not in a dead pocket)."""
        active = ~self.pocket
        for p in points:
            pt = shapely.Point(p)
            for b in self._hull_tree.query(pt, predicate="dwithin", distance=self.tol).tolist():
                active |= self.owner == b
        return active

    def snapped_blockers(self, points: Sequence[np.ndarray]
                         ) -> tuple[tuple[Polygon, ...], tuple[Polygon, ...]]:
        """The blockers' pieces, and the blockers, with each point within tol of one's
        boundary made a vertex of it.

        S or T on an obstacle edge is usually a rounding error off it (inside or out); as a
        vertex it lies exactly on the boundary, so segments leaving it outwards or along the
        edge are free and those entering the obstacle are not.
        """
        out = list(self.pieces)
        whole = list(self.blockers)
        for p in points:
            pt = shapely.Point(p)
            for b in self.tree.query(pt, predicate="dwithin", distance=self.tol).tolist():
                out[b] = shapely.snap(out[b], pt, self.tol)
            for b in self._whole.query(pt, predicate="dwithin", distance=self.tol).tolist():
                whole[b] = shapely.snap(whole[b], pt, self.tol)
        return tuple(out), tuple(whole)


_VIS_CACHE: dict[int, tuple[Scene, VisibilityGraph]] = {}


def visibility_graph(scene: Scene) -> VisibilityGraph:
    """The scene's (lazily built) reduced visibility graph, cached per scene object."""
    hit = _VIS_CACHE.get(id(scene.obstacles))
    if hit is not None and hit[0].obstacles is scene.obstacles:
        return hit[1]
    vg = VisibilityGraph(scene)
    if len(_VIS_CACHE) > 64:
        _VIS_CACHE.clear()
    _VIS_CACHE[id(scene.obstacles)] = (scene, vg)
    return vg


def clear_cache() -> None:
    """Forget every cached visibility graph (a benchmark that times one from scratch)."""
    _VIS_CACHE.clear()


def _wall_slabs(scene: Scene) -> list[Polygon]:
    """Thin rectangles just outside the walls, under every obstacle edge lying on a wall."""
    field = scene.field
    xmin, ymin, xmax, ymax = scene.bounds
    depth = 0.01 * max(xmax - xmin, ymax - ymin)
    slabs = []
    for o in scene.obstacles:
        contact = o.boundary.intersection(field.exterior)
        for part in shapely.get_parts(contact):
            if part.geom_type != "LineString" or part.length == 0:
                continue
            (x0, y0), (x1, y1) = part.coords[0], part.coords[-1]
            if x0 == x1 == xmin:
                slabs.append(shapely.box(xmin - depth, min(y0, y1), xmin, max(y0, y1)))
            elif x0 == x1 == xmax:
                slabs.append(shapely.box(xmax, min(y0, y1), xmax + depth, max(y0, y1)))
            elif y0 == y1 == ymin:
                slabs.append(shapely.box(min(x0, x1), ymin - depth, max(x0, x1), ymin))
            elif y0 == y1 == ymax:
                slabs.append(shapely.box(min(x0, x1), ymax, max(x0, x1), ymax + depth))
    return slabs


def _wall_pinches(scene: Scene) -> list[np.ndarray]:
    """Points where an obstacle touches a wall at an isolated point."""
    out = []
    for o in scene.obstacles:
        contact = o.boundary.intersection(scene.field.exterior)
        out += [np.array(g.coords[0]) for g in shapely.get_parts(contact)
                if g.geom_type == "Point"]
    return out


def _passes_through(segs: np.ndarray, p: np.ndarray, tol: float) -> np.ndarray:
    """Mask of segments whose interior (ends excluded) passes within tol of p."""
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    ll = np.einsum("ij,ij->i", d, d)
    t = np.einsum("ij,ij->i", p - a, d) / np.where(ll > 0, ll, 1.0)
    foot = a + np.clip(t, 0.0, 1.0)[:, None] * d
    near = np.hypot(*(foot - p).T) <= tol
    at_end = (np.hypot(*(a - p).T) <= tol) | (np.hypot(*(b - p).T) <= tol)
    return near & ~at_end


def _convex_corners(blockers: Sequence[Polygon], field: Polygon, tol: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Corners that bulge into free space, their ring neighbours (for tangency), and the
    blocker each belongs to."""
    pts, prevs, nxts, owners = [], [], [], []
    for b, part in enumerate(blockers):
        part = orient(part, sign=1.0)
        for ring in [part.exterior, *part.interiors]:
            c = np.asarray(ring.coords[:-1])
            if len(c) < 3:
                continue
            prev = np.concatenate([c[-1:], c[:-1]])
            nxt = np.concatenate([c[1:], c[:1]])
            turn = (c[:, 0] - prev[:, 0]) * (nxt[:, 1] - c[:, 1]) - \
                   (c[:, 1] - prev[:, 1]) * (nxt[:, 0] - c[:, 0])
            # The polygon lies to the left of each oriented ring, so a left turn bulges out.
            keep = turn > 0
            pts.append(c[keep])
            prevs.append(prev[keep])
            nxts.append(nxt[keep])
            owners.append(np.full(int(keep.sum()), b))
    if not pts:
        z = np.zeros((0, 2))
        return z, z, z, np.zeros(0, dtype=int)
    c, p, q = np.concatenate(pts), np.concatenate(prevs), np.concatenate(nxts)
    o = np.concatenate(owners)
    # Slab corners outside the field, and corners on a wall, are never turning points.
    inside = shapely.distance(field.exterior, shapely.points(c)) > tol
    inside &= shapely.covers(field, shapely.points(c))
    return c[inside], p[inside], q[inside], o[inside]


def _pocket_corners(blockers: Sequence[Polygon], corners: np.ndarray, owner: np.ndarray,
                    tree: shapely.STRtree) -> tuple[np.ndarray, tuple[Polygon, ...]]:
    """Mask of corners inside their blocker's convex hull (in a pocket or a hole) where that
    hull holds no other blocker, and the hulls.

    A shortest path between two points outside such a hull never enters it (the hull's edge
    across a pocket's mouth is free and shorter), so those corners only matter to a query
    whose S or T lies in the hull.
    """
    hulls = tuple(b.convex_hull for b in blockers)
    pocket = np.zeros(len(corners), dtype=bool)
    if not len(corners):
        return pocket, hulls
    for b, (blk, hull) in enumerate(zip(blockers, hulls)):
        mine = np.flatnonzero(owner == b)
        if not len(mine) or hull.area - blk.area <= 0:
            continue
        others = [int(j) for j in tree.query(hull, predicate="intersects") if j != b]
        if any(hull.relate_pattern(blockers[j], "T********") for j in others):
            continue
        on_hull = {tuple(v) for v in np.asarray(hull.exterior.coords).tolist()}
        pocket[mine] = [tuple(v) not in on_hull for v in corners[mine].tolist()]
    return pocket, hulls


def _tangent(u: np.ndarray, v: np.ndarray, prev: np.ndarray, nxt: np.ndarray,
             tol: float = 0.0) -> np.ndarray:
    """Mask: the line u -> v has both ring neighbours of corner u on one side (or on it).

    A neighbour within rounding of the line counts as on it, and so does a v within ``tol``
    of the line through u and a neighbour (S on the edge leaving u, say): a too generous
    answer only costs a visibility test, a too strict one loses the optimum.
    """
    d = v - u
    pu, nu = prev - u, nxt - u
    a = d[:, 0] * pu[:, 1] - d[:, 1] * pu[:, 0]
    b = d[:, 0] * nu[:, 1] - d[:, 1] * nu[:, 0]
    dn = np.hypot(d[:, 0], d[:, 1])
    lp, ln = np.hypot(pu[:, 0], pu[:, 1]), np.hypot(nu[:, 0], nu[:, 1])
    a = np.where(np.abs(a) <= np.maximum(1e-12 * dn, tol) * lp, 0.0, a)
    b = np.where(np.abs(b) <= np.maximum(1e-12 * dn, tol) * ln, 0.0, b)
    return np.sign(a) * np.sign(b) >= 0


def _visible(segs: np.ndarray, blockers: Sequence[Polygon], tree: shapely.STRtree) -> np.ndarray:
    """Mask of segments whose interior misses the interior of every blocker."""
    ok = np.ones(len(segs), dtype=bool)
    if len(segs) == 0 or not blockers:
        return ok
    lines = shapely.linestrings(segs)
    si, bi = tree.query(lines, predicate="intersects")
    if len(si):
        arr = np.array(blockers, dtype=object)
        # The polygon first: shapely then uses its prepared form (the pattern is symmetric).
        blocked = shapely.relate_pattern(arr[bi], lines[si], "T********")
        ok[si[blocked]] = False
    return ok


def global_optimum(scene: Scene, start: Sequence[float], target: Sequence[float],
                   bound: float | None = None) -> Optimum | None:
    """Shortest collision-free S -> T path among the obstacles, or None if T is enclosed.

    A* (straight-line distance to T, admissible) over the reduced visibility graph of S, T and
    the convex corners. ``bound`` is the length of any known free path (the corridor optimum):
    corners that cannot lie on a path that short (outside the ellipse around S and T) are never
    tested, which keeps big scenes fast; a bound that turns out too small is dropped.
    """
    vg = visibility_graph(scene)
    fr = vg.frame
    s0 = np.asarray(start, dtype=float)
    t0 = np.asarray(target, dtype=float)
    if np.array_equal(s0, t0):
        return Optimum(0.0, frozen(np.array([s0, t0]), float), None)
    s, t = fr.local(s0), fr.local(t0)
    if bound is not None and math.isfinite(bound):
        found = _astar(vg, s, t, bound / fr.scale * (1 + 1e-9) + 4 * vg.tol)
        if found is not None:
            return _to_world(fr, found, s0, t0)
    found = _astar(vg, s, t, None)
    return None if found is None else _to_world(fr, found, s0, t0)


def _to_world(fr: Frame, found: tuple[float, np.ndarray], s0: np.ndarray, t0: np.ndarray
              ) -> Optimum:
    length, local_path = found
    path = fr.world(local_path)
    path[0], path[-1] = s0, t0
    return Optimum(float(length * fr.scale), frozen(path, float), None)


def _astar(vg: VisibilityGraph, s: np.ndarray, t: np.ndarray, bound: float | None
           ) -> tuple[float, np.ndarray] | None:
    """A* from s to t in the local frame; only corners within ``bound`` (an ellipse) count."""
    c = vg.local_corners
    k = len(c)
    ends = vg.snapped_blockers([s, t])
    if vg._clear(np.array([[s, t]]), ends)[0]:
        return float(math.dist(s, t)), np.array([s, t])
    to_t_dist = np.hypot(*(c - t).T) if k else np.zeros(0)
    from_s_dist = np.hypot(*(c - s).T) if k else np.zeros(0)
    pts = np.vstack([c.reshape(-1, 2), s, t])
    src, dst = k, k + 1
    # S joins the corners it sees along a tangent; T is reached from corners tangent to it.
    active = vg.active_corners([s, t])
    s_ok = _tangent(c, np.broadcast_to(s, (k, 2)), vg.prev, vg.next, vg.tol) & active
    if bound is not None:
        s_ok &= from_s_dist + to_t_dist <= bound
    from_s = np.flatnonzero(s_ok)
    if len(from_s):
        from_s = from_s[vg._clear(np.stack([np.broadcast_to(s, (len(from_s), 2)),
                                            c[from_s]], axis=1), ends)]
    to_t = _tangent(c, np.broadcast_to(t, (k, 2)), vg.prev, vg.next, vg.tol)
    sees_t: dict[int, bool] = {}

    dist = {src: 0.0}
    pred = {src: -1}
    heap = [(math.dist(s, t), 0.0, src)]
    done: set[int] = set()
    while heap:
        _, d, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == dst:
            break
        if u == src:
            nbrs = from_s
        else:
            among = active
            if bound is not None:
                among = active & (np.hypot(*(c - c[u]).T) + to_t_dist <= bound - d)
            nbrs = vg.neighbours(u, among)
            if to_t[u]:
                if u not in sees_t:
                    sees_t[u] = bool(vg._clear(np.array([[c[u], t]]), ends)[0])
                if sees_t[u]:
                    nbrs = np.append(nbrs, dst)
        steps = np.hypot(*(pts[nbrs] - pts[u]).T) if len(nbrs) else ()
        for v, w in zip(nbrs.tolist(), np.asarray(steps).tolist()):
            nd = d + w
            if v not in done and nd < dist.get(v, math.inf):
                dist[v] = nd
                pred[v] = u
                heapq.heappush(heap, (nd + float(math.dist(pts[v], t)), nd, v))
    if dst not in done:
        return None
    nodes = [dst]
    while nodes[-1] != src:
        nodes.append(pred[nodes[-1]])
    return float(dist[dst]), pts[nodes[::-1]]
