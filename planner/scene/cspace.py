"""The configuration space of a round robot: obstacles inflated by its radius, walls moved in.

A disc of radius R fits where its centre keeps R clearance from every obstacle and wall, so
planning for it is planning for a point in the *configuration scene*: every obstacle grown by R
(shapely ``buffer``), overlapping grown obstacles merged (``unary_union``), the field shrunk by
R on every side, and the grown obstacles clipped to the shrunk field (the loader wants
obstacles inside the bounds). Every consumer of :func:`planner.runs.problem.problem_for` plans on
it; ``Problem.scene`` stays the user's scene.

Join style: **round, 3 segments per quarter turn, circumscribed**. shapely draws a round join
with its vertices on the arc, so its chords cut into the clearance. GEOS splits a corner's turn
into round(turn / quantum) equal segments (quantum = pi / (2 q), q = ``QUAD_SEGS``), so a
segment spans up to 1.5 quanta and its chord sags to R cos(0.75 quantum) from the vertex;
growing by R / cos(0.75 quantum) instead puts every chord outside the arc of radius R. So every
point of the outline keeps *at least* R from the real obstacle (the guarantee the tests check
with shapely distances) and at most ``GROWTH`` R = 1 / cos(pi / 8) R = 1.082 R (along the edges
and at the corners' vertices; an 8 % overestimate). q = 3 adds about 12 vertices per convex
obstacle. A mitre join adds no vertex at a convex corner but reaches up to R / sin(theta / 2)
out (2 R at the mitre limit 2): on ``concave`` with R = 5 it closes a passage that a disc
passes, and the global optimum grows by more than half; q = 8 is a few tenths of a percent
shorter than q = 3 for about twice the vertices (docs/free-space.md, "Robot radius", measures
all three: benchmarks/radius_cost.py).

Degenerate leftovers are handled so the configuration scene always passes the loader's
checks: merged obstacles with holes (grown walls around a room, a ring of obstacles around S)
are cut into hole-free pieces that share edges (:func:`cut_holes`), so the free space inside
stays free; grown obstacles that touch at a single point are joined by growing them by the
tolerance once more; slivers thinner than the tolerance left by the clipping are dropped.

Radius 0 returns the scene itself (same object), so scenes without a radius are bit-identical.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from planner.geometry import tolerance
from planner.scene.errors import SceneError, fmt_num, fmt_point
from planner.scene.model import Scene, check_obstacles

__all__ = ["JOIN_STYLE", "QUAD_SEGS", "GROWTH", "configuration_scene", "inflated_outlines",
           "check_clearance", "clearance", "cut_holes"]

JOIN_STYLE = "round"
QUAD_SEGS = 3
"""Segments of a quarter turn of a grown corner."""


def _growth(quad_segs: int) -> float:
    """Growth factor so that a round join's chords keep R: GEOS's segments span up to 1.5
    quanta of pi / (2 q), a chord's middle lies cos(half its span) in from the arc."""
    return 1.0 / math.cos(0.75 * math.pi / (2 * quad_segs))


GROWTH = _growth(QUAD_SEGS)
"""Obstacles grow by GROWTH * R (1.0824 for q = 3): every chord of a corner keeps R."""
_MITRE_LIMIT = 2.0

_POINT_TOUCH_ROUNDS = 4
"""Times grown obstacles touching at a point are joined (each round can only join more)."""


@dataclass(frozen=True)
class _Inflated:
    """The configuration geometry of one (obstacles, bounds, radius): S/T do not matter."""

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Polygon, ...]
    grown: tuple[Polygon, ...]  # each real obstacle's own buffer, for messages
    tree: shapely.STRtree | None


_CACHE: dict[tuple[int, tuple[float, ...], float], tuple[tuple[Polygon, ...], _Inflated]] = {}
_LOCK = threading.Lock()
_MAX_CACHED = 64


def configuration_scene(scene: Scene) -> Scene:
    """The scene a point robot sees for a disc robot of radius ``scene.radius``.

    Obstacles inflated by R (round joins outside the arc, merged where they overlap, holes
    cut open), bounds
    moved in by R, no explicit links (the file's links were drawn for the real obstacles and
    cross the grown ones: the configuration scene builds its own), radius 0. S and T are the
    scene's, checked for clearance. Radius 0 returns ``scene`` itself. The result remembers
    the real scene (``Scene.inflated_from``) for its S/T messages, and repeated calls on one
    scene object return one object.

    Raises:
        SceneError: S or T closer than R to an obstacle or a wall (one line naming it, R and
            the obstacle), or an inflated geometry the loader refuses (a bug or a degenerate
            corner case; one line).
    """
    if not scene.radius:
        return scene
    memo = scene.__dict__.get("_configuration_scene")
    if memo is not None:
        return memo
    inf = _inflated(scene)
    check_clearance(scene, "start", scene.start)
    check_clearance(scene, "target", scene.target)
    base = Scene(name=scene.name, description=scene.description, bounds=inf.bounds,
                 obstacles=inf.obstacles, start=scene.start, target=scene.target, links=None,
                 source=scene.source)
    out = base.with_endpoints(scene.start, scene.target)  # snaps S/T onto grown vertices
    object.__setattr__(out, "_inflated_from", scene)
    object.__setattr__(scene, "_configuration_scene", out)
    return out


def inflated_outlines(scene: Scene) -> tuple[Polygon, ...]:
    """The obstacles of :func:`configuration_scene`, to draw around the real ones (merged
    where grown obstacles overlap, clipped to the moved-in walls ``configuration_scene(scene)
    .bounds``); empty for radius 0."""
    if not scene.radius:
        return ()
    return _inflated(scene).obstacles


def check_clearance(scene: Scene, what: str, point: Sequence[float]) -> None:
    """Refuse a start/target closer than ``scene.radius`` to a wall or an obstacle (more
    exactly: inside the configuration scene's obstacles; on their outline is allowed).

    Raises:
        SceneError: one line naming the point, R, and the wall or real obstacle.
    """
    r = scene.radius
    if not r:
        return
    inf = _inflated(scene)
    x, y = float(point[0]), float(point[1])
    label = {"start": "start S", "target": "target T"}.get(what, what)
    where = f"{scene.source}: {label} {fmt_point((x, y))}"
    tol = tolerance(scene.bounds)
    xmin, ymin, xmax, ymax = scene.bounds
    gap, wall = min((x - xmin, "left"), (xmax - x, "right"), (y - ymin, "bottom"),
                    (ymax - y, "top"))
    if gap < r - tol:
        raise SceneError(f"{where} is {gap:.6g} from the {wall} wall, closer than the robot "
                         f"radius {fmt_num(r)}")
    if inf.tree is None:
        return
    pt = Point(x, y)
    hits = inf.tree.query(pt, predicate="intersects")
    if not any(inf.obstacles[i].exterior.distance(pt) > tol for i in hits.tolist()):
        return
    real = np.array(scene.obstacles, dtype=object)
    dist = shapely.distance(real, pt)
    i = int(np.argmin(dist))
    d = float(dist[i])
    if d < r:
        raise SceneError(f"{where} is {d:.6g} from obstacle {i + 1}, closer than the robot "
                         f"radius {fmt_num(r)}")
    if inf.grown[i].contains(pt):
        raise SceneError(f"{where} is {d:.6g} from obstacle {i + 1}, inside its outline "
                         f"grown by the robot radius {fmt_num(r)} (grown by {GROWTH * r:.6g} so "
                         f"that its rounded corners, polygons, stay outside the radius)")
    # only where grown obstacles meeting at a point were joined by a tolerance more
    raise SceneError(f"{where} lies where the obstacles inflated by the robot radius "
                     f"{fmt_num(r)} meet (nearest: obstacle {i + 1}, {d:.6g} away)")


def _inflated(scene: Scene) -> _Inflated:
    """The cached configuration geometry; keyed by the obstacles tuple's identity (copies
    with another S/T share it) and checked against it, as planner.freespace.frame does."""
    key = (id(scene.obstacles), tuple(scene.bounds), float(scene.radius))
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None and hit[0] is scene.obstacles:
        return hit[1]
    out = _build(scene)
    with _LOCK:
        if len(_CACHE) >= _MAX_CACHED:
            _CACHE.clear()
        _CACHE[key] = (scene.obstacles, out)
    return out


def _build(scene: Scene, join: str = JOIN_STYLE, quad_segs: int = QUAD_SEGS) -> _Inflated:
    """The configuration geometry (``join``/``quad_segs`` other than the defaults only for
    benchmarks/radius_cost.py, which compares them)."""
    r = scene.radius
    xmin, ymin, xmax, ymax = scene.bounds
    inner = (xmin + r, ymin + r, xmax - r, ymax - r)
    if not scene.obstacles:
        return _Inflated(inner, (), (), None)
    tol = tolerance(scene.bounds)
    grow = r if join == "mitre" else r * _growth(quad_segs)  # chords outside the R arc
    grown = shapely.buffer(np.array(scene.obstacles, dtype=object), grow, join_style=join,
                           mitre_limit=_MITRE_LIMIT, quad_segs=quad_segs)
    field = box(*inner)
    parts = _filled(shapely.intersection(shapely.union_all(grown), field), tol)
    for _ in range(_POINT_TOUCH_ROUNDS):
        touching = _touching(parts)
        if not touching.any():
            break
        # Two grown obstacles meeting at one point leave a zero-width gap the loader refuses:
        # grow those a tolerance more (only ever larger, so the clearance still holds).
        bigger = shapely.buffer(parts[touching], 2 * tol, join_style="mitre",
                                mitre_limit=_MITRE_LIMIT)
        joined = shapely.union_all(np.concatenate([bigger, parts[~touching]]))
        parts = _filled(shapely.intersection(joined, field), tol)
    rings = [[list(p) for p in shapely.get_coordinates(shapely.get_exterior_ring(g))[:-1]
              .tolist()] for g in parts.tolist()]
    source = f"{scene.source} (robot radius {fmt_num(r)}, configuration space)"
    obstacles = check_obstacles(source, inner, rings)
    tree = shapely.STRtree(np.array(obstacles, dtype=object)) if obstacles else None
    return _Inflated(inner, obstacles, tuple(grown.tolist()), tree)


def _filled(geom: shapely.Geometry, tol: float) -> np.ndarray:
    """The polygons of ``geom`` cut into hole-free pieces (:func:`cut_holes`), minus slivers
    thinner than ``tol`` (mean width 2 A / P)."""
    pieces = [piece for g in shapely.get_parts(geom).tolist()
              if g.geom_type == "Polygon" and not g.is_empty for piece in cut_holes(g)]
    parts = np.array(pieces, dtype=object)
    if not len(parts):
        return parts
    wide = 2 * shapely.area(parts) >= tol * shapely.length(parts)
    return parts[wide]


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


def _touching(parts: np.ndarray) -> np.ndarray:
    """Which of the (interior-disjoint) parts meet another one."""
    out = np.zeros(len(parts), dtype=bool)
    if len(parts) < 2:
        return out
    left, right = shapely.STRtree(parts).query(parts, predicate="intersects")
    other = left != right
    out[left[other]] = True
    return out


def clearance(scene: Scene, path: Sequence[Sequence[float]] | np.ndarray) -> float:
    """The smallest distance from a polyline to the scene's real obstacles and walls (for
    tests and reports: at least ``scene.radius`` for every planned path)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    line = shapely.LineString(pts) if len(pts) > 1 else Point(pts[0])
    best = math.inf
    if scene.obstacles:
        best = float(shapely.distance(np.array(scene.obstacles, dtype=object), line).min())
    xmin, ymin, xmax, ymax = scene.bounds
    walls = min(pts[:, 0].min() - xmin, xmax - pts[:, 0].max(), pts[:, 1].min() - ymin,
                ymax - pts[:, 1].max())
    return min(best, float(walls))
