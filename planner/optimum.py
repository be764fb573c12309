"""Exact references for the colony: the corridor optimum and the global optimum.

* Corridor optimum: the shortest path from S to T that crosses the given link lines in order.
  Consecutive link lines bound a common convex cell, so they form a channel and the funnel
  algorithm (string pulling) solves it exactly in linear time.
* Global optimum: the shortest collision-free path among the obstacles, by Dijkstra over the
  visibility graph of S, T and the obstacles' convex corners (only those can be turning points).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from planner.geometry import frozen, path_length, tolerance
from planner.scene import Scene


@dataclass(frozen=True)
class Optimum:
    """An exact shortest path: its ``length``, its ``path`` points and, for a corridor, the
    ``lambdas`` where it crosses each link line (0 at end A, 1 at end B)."""

    length: float
    path: np.ndarray
    lambdas: np.ndarray | None = None


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """> 0 when b lies to the left of the ray o -> a."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def orient_portals(start: Sequence[float], target: Sequence[float],
                   portals: np.ndarray) -> np.ndarray:
    """(n, 2) booleans per portal: True where end B is on the traveller's left."""
    s = np.asarray(start, dtype=float)
    t = np.asarray(target, dtype=float)
    mids = portals.mean(axis=1)
    n = len(portals)
    flip = np.zeros(n, dtype=bool)
    for i, (a, b) in enumerate(portals):
        prev = s if i == 0 else mids[i - 1]
        nxt = t if i == n - 1 else mids[i + 1]
        side = _cross(a, b, prev)
        if abs(side) <= 1e-13 * (np.abs(a).max() + np.abs(b - a).max()) * np.abs(b - a).max():
            side = -_cross(a, b, nxt)
        if side == 0.0:
            side = -_cross(a, b, a + (t - s))
        flip[i] = side > 0  # prev on the left of A->B: travelling across, B is on the left
    return flip


def corridor_optimum(start: Sequence[float], target: Sequence[float],
                     portals: np.ndarray) -> Optimum:
    """Shortest S -> T path crossing ``portals`` (n, 2, 2) in order: the funnel algorithm.

    Returns the path as S, Q_1 .. Q_n, T (one point per portal) so it is directly comparable
    with a colony's path, with the lambda of each crossing.
    """
    s = np.asarray(start, dtype=float)
    t = np.asarray(target, dtype=float)
    portals = np.asarray(portals, dtype=float).reshape(-1, 2, 2)
    n = len(portals)
    if n == 0:
        path = np.array([s, t])
        return Optimum(path_length(path), frozen(path, float), frozen(np.zeros(0), float))
    flip = orient_portals(s, t, portals)
    lefts = [s] + [p[1] if f else p[0] for p, f in zip(portals, flip)] + [t]
    rights = [s] + [p[0] if f else p[1] for p, f in zip(portals, flip)] + [t]
    # Cross products are length^2; their rounding error grows with |coordinates| * extent.
    every = np.vstack([portals.reshape(-1, 2), s, t])
    extent = float(np.ptp(every, axis=0).max())
    eps = 1e-13 * (float(np.abs(every).max()) + extent) * extent

    apex, left, right = s, s, s
    apex_i = left_i = right_i = 0
    corners: list[tuple[int, np.ndarray]] = [(0, s)]

    def nearer(p: np.ndarray, q: np.ndarray) -> bool:
        """p lies on the ray apex -> q no farther than q (a zero-width funnel is not crossed)."""
        return float(np.dot(p - apex, p - apex)) <= float(np.dot(q - apex, q - apex))

    i = 1
    budget = 4 * (n + 2) ** 2  # each restart moves the apex forward; this is a safety net
    while i < len(lefts):
        budget -= 1
        if budget < 0:  # pragma: no cover - would be a bug, never hang a server on it
            raise RuntimeError("funnel algorithm did not converge")
        lp, rp = lefts[i], rights[i]
        # Tighten the right side of the funnel (a repeated endpoint only moves its index).
        if np.array_equal(rp, right):
            right_i = i
        elif _cross(apex, right, rp) >= -eps:
            side = _cross(apex, left, rp)
            if np.array_equal(apex, right) or side < -eps or (side <= eps and nearer(rp, left)):
                right, right_i = rp, i
            else:
                apex, apex_i = left, left_i
                corners.append((apex_i, apex))
                left = right = apex
                left_i = right_i = apex_i
                i = apex_i + 1
                continue
        # Tighten the left side.
        if np.array_equal(lp, left):
            left_i = i
        elif _cross(apex, left, lp) <= eps:
            side = _cross(apex, right, lp)
            if np.array_equal(apex, left) or side > eps or (side >= -eps and nearer(lp, right)):
                left, left_i = lp, i
            else:
                apex, apex_i = right, right_i
                corners.append((apex_i, apex))
                left = right = apex
                left_i = right_i = apex_i
                i = apex_i + 1
                continue
        i += 1
    corners.append((n + 1, t))

    lambdas = np.empty(n)
    for (j, pj), (k, pk) in zip(corners[:-1], corners[1:]):
        for m in range(j + 1, k + 1):
            if m > n:
                continue
            lambdas[m - 1] = _crossing(pj, pk, portals[m - 1])
        if 1 <= j <= n:
            a, b = portals[j - 1]
            lambdas[j - 1] = _param_on(a, b, pj)
    lambdas += 0.0  # no -0.0 in the output
    pts = portals[:, 0] + (portals[:, 1] - portals[:, 0]) * lambdas[:, None]
    path = np.vstack([s, pts, t])
    return Optimum(path_length(path), frozen(path, float), frozen(lambdas, float))


def _param_on(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    d = b - a
    return float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0))


def _crossing(p: np.ndarray, q: np.ndarray, portal: np.ndarray) -> float:
    """Lambda where the segment p-q meets the portal's line (clipped to the portal)."""
    a, b = portal
    u = b - a
    r = q - p
    den = r[0] * u[1] - r[1] * u[0]
    if abs(den) <= 1e-300:
        return _param_on(a, b, p)
    lam = ((a[0] - p[0]) * r[1] - (a[1] - p[1]) * r[0]) / den
    return float(np.clip(lam, 0.0, 1.0))


# --- global optimum: visibility graph -------------------------------------------------------

class VisibilityGraph:
    """Convex obstacle corners of a scene and, on demand, the tangent free segments between.

    ``blockers`` are the obstacles merged with slabs outside the field wherever an obstacle's
    edge lies on a wall, so that a segment running along the wall there counts as blocked.
    A corner's neighbours are computed the first time a search reaches it and kept, so big
    scenes pay only for the corners their queries explore; ``edges`` builds the whole graph
    (for drawing it).
    """

    def __init__(self, scene: Scene) -> None:
        union = shapely.unary_union([*scene.obstacles, *_wall_slabs(scene)])
        self.blockers: tuple[Polygon, ...] = (
            tuple(shapely.get_parts(union)) if not union.is_empty else ())
        self.tree = shapely.STRtree(self.blockers)
        self.tol = tolerance(scene.bounds)
        # Where an obstacle touches a wall at a single point the gap has zero width: no path
        # may run through it (and no shortest path turns at a wall point).
        self.pinches = _wall_pinches(scene)
        corners, self.prev, self.next = _convex_corners(self.blockers, scene.field, self.tol)
        self.corners = frozen(corners, float)
        self._neighbours: dict[int, np.ndarray] = {}
        self._edges: np.ndarray | None = None

    def neighbours(self, i: int) -> np.ndarray:
        """Corners visible from corner i along lines tangent at both ends (cached)."""
        hit = self._neighbours.get(i)
        if hit is None:
            c = self.corners
            n = len(c)
            u = np.broadcast_to(c[i], (n, 2))
            cand = _tangent(u, c, np.broadcast_to(self.prev[i], (n, 2)),
                            np.broadcast_to(self.next[i], (n, 2))) & \
                _tangent(c, u, self.prev, self.next)
            cand[i] = False
            idx = np.flatnonzero(cand)
            ok = self._clear(np.stack([u[idx], c[idx]], axis=1))
            hit = idx[ok]
            self._neighbours[i] = hit
        return hit

    @property
    def edges(self) -> np.ndarray:
        """Every corner-to-corner edge (i < j) of the reduced visibility graph."""
        if self._edges is None:
            pairs = [(i, int(j)) for i in range(len(self.corners)) for j in self.neighbours(i)
                     if i < j]
            self._edges = np.array(pairs, dtype=int).reshape(-1, 2)
        return self._edges

    def sees(self, points: np.ndarray, p: np.ndarray, tangent_at_points: bool) -> np.ndarray:
        """Mask of ``points`` (corners if ``tangent_at_points``) from which p is visible."""
        m = len(points)
        if m == 0:
            return np.zeros(0, dtype=bool)
        q = np.broadcast_to(p, (m, 2))
        return self._clear(np.stack([q, points], axis=1))

    def _clear(self, segs: np.ndarray) -> np.ndarray:
        """Segments that miss every blocker's interior and every wall pinch point."""
        ok = _visible(segs, self.blockers, self.tree)
        for p in self.pinches:
            ok &= ~_passes_through(segs, p, self.tol)
        return ok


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
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corners that bulge into free space, with their ring neighbours (for tangency)."""
    pts, prevs, nxts = [], [], []
    for part in blockers:
        part = orient(part, sign=1.0)
        for ring in [part.exterior, *part.interiors]:
            c = np.asarray(ring.coords[:-1])
            if len(c) < 3:
                continue
            prev, nxt = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
            turn = (c[:, 0] - prev[:, 0]) * (nxt[:, 1] - c[:, 1]) - \
                   (c[:, 1] - prev[:, 1]) * (nxt[:, 0] - c[:, 0])
            # The polygon lies to the left of each oriented ring, so a left turn bulges out.
            keep = turn > 0
            pts.append(c[keep])
            prevs.append(prev[keep])
            nxts.append(nxt[keep])
    if not pts:
        z = np.zeros((0, 2))
        return z, z, z
    c, p, q = np.concatenate(pts), np.concatenate(prevs), np.concatenate(nxts)
    # Slab corners outside the field, and corners on a wall, are never turning points.
    inside = shapely.distance(field.exterior, shapely.points(c)) > tol
    inside &= shapely.covers(field, shapely.points(c))
    return c[inside], p[inside], q[inside]


def _tangent(u: np.ndarray, v: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Mask: the line u -> v has both ring neighbours of corner u on one side (or on it)."""
    d = v - u
    a = d[:, 0] * (prev[:, 1] - u[:, 1]) - d[:, 1] * (prev[:, 0] - u[:, 0])
    b = d[:, 0] * (nxt[:, 1] - u[:, 1]) - d[:, 1] * (nxt[:, 0] - u[:, 0])
    return a * b >= 0


def _visible(segs: np.ndarray, blockers: Sequence[Polygon], tree: shapely.STRtree) -> np.ndarray:
    """Mask of segments whose interior misses the interior of every blocker."""
    ok = np.ones(len(segs), dtype=bool)
    if len(segs) == 0 or not blockers:
        return ok
    lines = shapely.linestrings(segs)
    si, bi = tree.query(lines, predicate="intersects")
    if len(si):
        arr = np.array(blockers, dtype=object)
        blocked = shapely.relate_pattern(lines[si], arr[bi], "T********")
        ok[si[blocked]] = False
    return ok


def global_optimum(scene: Scene, start: Sequence[float], target: Sequence[float]
                   ) -> Optimum | None:
    """Shortest collision-free S -> T path among the obstacles, or None if T is enclosed.

    A* (straight-line distance to T, admissible) over the reduced visibility graph of S, T and
    the convex corners; corner neighbours come from the scene's cached graph.
    """
    vg = visibility_graph(scene)
    s = np.asarray(start, dtype=float)
    t = np.asarray(target, dtype=float)
    c = vg.corners
    k = len(c)
    if vg.sees(t[None, :], s, False)[0]:
        path = np.array([s, t])
        return Optimum(path_length(path), frozen(path, float), None)
    pts = np.vstack([c.reshape(-1, 2), s, t])
    src, dst = k, k + 1
    # S joins the corners it sees along a tangent; T is reached from corners tangent to it.
    from_s = np.flatnonzero(_tangent(c, np.broadcast_to(s, (k, 2)), vg.prev, vg.next))
    from_s = from_s[vg.sees(c[from_s], s, True)]
    to_t = _tangent(c, np.broadcast_to(t, (k, 2)), vg.prev, vg.next)
    sees_t: dict[int, bool] = {}

    def h(i: int) -> float:
        return math.dist(pts[i], t)

    dist = {src: 0.0}
    pred = {src: -1}
    heap = [(h(src), 0.0, src)]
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
            nbrs = vg.neighbours(u)
            if to_t[u]:
                if u not in sees_t:
                    sees_t[u] = bool(vg.sees(c[u][None, :], t, True)[0])
                if sees_t[u]:
                    nbrs = np.append(nbrs, dst)
        steps = np.hypot(*(pts[nbrs] - pts[u]).T) if len(nbrs) else ()
        for v, w in zip(nbrs.tolist(), np.asarray(steps).tolist()):
            nd = d + w
            if v not in done and nd < dist.get(v, math.inf):
                dist[v] = nd
                pred[v] = u
                heapq.heappush(heap, (nd + h(v), nd, v))
    if dst not in done:
        return None
    nodes = [dst]
    while nodes[-1] != src:
        nodes.append(pred[nodes[-1]])
    path = pts[nodes[::-1]]
    return Optimum(float(dist[dst]), frozen(path, float), None)
