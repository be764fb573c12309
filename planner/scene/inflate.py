"""Obstacles inflated by a round robot's radius, and the clearance check of a start or target,
on plain values (bounds, obstacle polygons, radius): below the Scene, whose new S, T or radius
are checked here, and below :mod:`planner.scene.cspace`, which builds the configuration scene
from the same geometry.

A disc of radius R fits where its centre keeps R clearance from every obstacle and wall: every
obstacle grown by R (shapely ``buffer``), overlapping grown obstacles merged (``unary_union``),
the field shrunk by R on every side, and the grown obstacles clipped to the shrunk field (the
loader wants obstacles inside the bounds).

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

Degenerate leftovers are handled so the grown obstacles always pass the loader's checks:
merged obstacles with holes (grown walls around a room, a ring of obstacles around S) are cut
into hole-free pieces that share edges (:func:`planner.geometry.cut_holes`), so the free space
inside stays free; grown obstacles that touch at a single point are joined by growing them by
the tolerance once more; slivers thinner than the tolerance left by the clipping are dropped.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from planner.geometry import cut_holes, tolerance
from planner.scene.errors import SceneError, fmt_num, fmt_point
from planner.scene.obstacles import check_obstacles

__all__ = ["JOIN_STYLE", "QUAD_SEGS", "GROWTH", "Inflated", "inflate", "inflated",
           "check_clearance"]

Bounds = tuple[float, float, float, float]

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
class Inflated:
    """The configuration geometry of one (obstacles, bounds, radius): S/T do not matter."""

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Polygon, ...]
    grown: tuple[Polygon, ...]  # each real obstacle's own buffer, for messages
    tree: shapely.STRtree | None


_CACHE: dict[tuple[int, tuple[float, ...], float], tuple[tuple[Polygon, ...], Inflated]] = {}
_LOCK = threading.Lock()
_MAX_CACHED = 64


def check_clearance(source: str, bounds: Bounds, obstacles: tuple[Polygon, ...], radius: float,
                    what: str, point: Sequence[float]) -> None:
    """Refuse a start/target closer than ``radius`` to a wall of ``bounds`` or one of the
    ``obstacles`` (more exactly: inside the configuration scene's obstacles, :func:`inflated`;
    on their outline is allowed); ``source`` names the scene in the message.

    Raises:
        SceneError: one line naming the point, R, and the wall or real obstacle.
    """
    r = radius
    if not r:
        return
    inf = inflated(source, bounds, obstacles, r)
    x, y = float(point[0]), float(point[1])
    label = {"start": "start S", "target": "target T"}.get(what, what)
    where = f"{source}: {label} {fmt_point((x, y))}"
    tol = tolerance(bounds)
    xmin, ymin, xmax, ymax = bounds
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
    real = np.array(obstacles, dtype=object)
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


def inflated(source: str, bounds: Bounds, obstacles: tuple[Polygon, ...], radius: float
             ) -> Inflated:
    """:func:`inflate` cached; keyed by the obstacles tuple's identity (copies of a scene with
    another S/T share it) and checked against it, as planner.freespace.frame does."""
    key = (id(obstacles), tuple(bounds), float(radius))
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None and hit[0] is obstacles:
        return hit[1]
    out = inflate(source, bounds, obstacles, radius)
    with _LOCK:
        if len(_CACHE) >= _MAX_CACHED:
            _CACHE.clear()
        _CACHE[key] = (obstacles, out)
    return out


def inflate(source: str, bounds: Bounds, obstacles: tuple[Polygon, ...], radius: float,
            join: str = JOIN_STYLE, quad_segs: int = QUAD_SEGS) -> Inflated:
    """The configuration geometry of ``obstacles`` in ``bounds`` for a disc of ``radius``
    (``source`` names the scene in a message; ``join``/``quad_segs`` other than the defaults
    only for benchmarks/radius_cost.py, which compares them).

    Raises:
        SceneError: an inflated geometry the loader refuses (a bug or a degenerate corner
            case; one line).
    """
    r = radius
    xmin, ymin, xmax, ymax = bounds
    inner = (xmin + r, ymin + r, xmax - r, ymax - r)
    if not obstacles:
        return Inflated(inner, (), (), None)
    tol = tolerance(bounds)
    grow = r if join == "mitre" else r * _growth(quad_segs)  # chords outside the R arc
    grown = shapely.buffer(np.array(obstacles, dtype=object), grow, join_style=join,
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
    where = f"{source} (robot radius {fmt_num(r)}, configuration space)"
    out = check_obstacles(where, inner, rings)
    tree = shapely.STRtree(np.array(out, dtype=object)) if out else None
    return Inflated(inner, out, tuple(grown.tolist()), tree)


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


def _touching(parts: np.ndarray) -> np.ndarray:
    """Which of the (interior-disjoint) parts meet another one."""
    out = np.zeros(len(parts), dtype=bool)
    if len(parts) < 2:
        return out
    left, right = shapely.STRtree(parts).query(parts, predicate="intersects")
    other = left != right
    out[left[other]] = True
    return out
