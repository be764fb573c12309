"""The normalised frame the geometry works in, and the scene as the geometry sees it.

Contract 1 (docs/scene-format.md): a scene may lie anywhere in |c| <= 1e100 with any size down
to 1e-100. Predicates with absolute epsilons, cross products (length^2) and areas under- or
overflow at such scales, so the free-space model and the optima translate the field's lower-left
corner to the origin and divide by a power of two close to max(width, height). Dividing by a
power of two is exact, so an unshifted scene (the paper's) gives bit-identical numbers, and a
scaled copy gives the same answers scaled.

``local_scene`` also closes gaps too narrow to pass: two obstacles closer than the tolerance
(but not sharing an edge) are joined by a small bridge into one obstacle, and an obstacle vertex
within the tolerance of a wall is moved onto the wall (a wall pinch, closed to paths). Both
models, link lines and visibility graph, then see the same obstacles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from planner.geometry import Raster, tolerance
from planner.scene.model import Scene


@dataclass(frozen=True)
class Frame:
    """World <-> local map: ``local = (world - origin) / scale`` with ``scale`` a power of 2."""

    origin: tuple[float, float]
    scale: float

    @classmethod
    def of(cls, bounds: Sequence[float]) -> Frame:
        """The frame of a field: its lower-left corner, and 2^e >= max(width, height)."""
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        extent = max(xmax - xmin, ymax - ymin)
        if not (math.isfinite(extent) and extent > 0):
            raise ValueError(f"field extent must be finite and > 0, got {extent}")
        _, e = math.frexp(extent)
        return cls((xmin, ymin), math.ldexp(1.0, e))

    @classmethod
    def around(cls, points: np.ndarray) -> Frame:
        """The frame of a point set's bounding box (for callers without a scene)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        extent = float(max(hi - lo))
        if extent <= 0 or not math.isfinite(extent):
            return cls((float(lo[0]), float(lo[1])), 1.0)
        return cls.of((lo[0], lo[1], lo[0] + extent, lo[1] + extent))

    def local(self, pts: np.ndarray | Sequence[float]) -> np.ndarray:
        """World points (..., 2) in the local frame."""
        return (np.asarray(pts, dtype=float) - np.asarray(self.origin)) / self.scale

    def world(self, pts: np.ndarray | Sequence[float]) -> np.ndarray:
        """Local points (..., 2) back in the world frame."""
        return np.asarray(pts, dtype=float) * self.scale + np.asarray(self.origin)

    def local_geom(self, geom: Any) -> Any:  # any shapely geometry (or array), the same kind
        """A shapely geometry (or array of them) in the local frame."""
        return shapely.transform(geom, self.local)

    def world_geom(self, geom: Any) -> Any:
        """A shapely geometry (or array of them) back in the world frame."""
        return shapely.transform(geom, self.world)


@dataclass(frozen=True)
class LocalScene:
    """A scene in its normalised frame, with too-narrow gaps closed.

    ``scene`` is a Scene in local coordinates (bounds within [0, 1], obstacles the effective
    ones: bridged groups merged into one polygon, so their count may differ from the file's);
    ``tol`` is the world tolerance in local units; ``world`` the scene it came from.
    """

    world: Scene
    frame: Frame
    scene: Scene
    tol: float
    bridged: int
    # Derived per-scene structures shared by the free-space build and the visibility graph
    # (the obstacles shrunk by tol, their raster), made on first use.
    cache: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def shrunk(self) -> Any:  # a prepared shapely geometry, or None without obstacles
        """The obstacles shrunk by tol (prepared): a point inside is inside beyond rounding."""
        if "shrunk" not in self.cache:
            core = None
            if self.scene.obstacles:
                core = shapely.multipolygons(list(self.scene.obstacles)).buffer(
                    -self.tol, join_style="mitre")
                shapely.prepare(core)
            self.cache["shrunk"] = core
        return self.cache["shrunk"]

    def raster(self) -> Raster:
        """Raster of the cells lying wholly inside an obstacle (``planner.geometry.Raster``)."""
        if "raster" not in self.cache:
            self.cache["raster"] = Raster(self.scene.obstacles, self.scene.bounds, self.tol)
        return self.cache["raster"]

    @property
    def eps(self) -> float:
        """Numerical slack for internal predicates: far below ``tol``, above rounding."""
        return self.tol * 1e-3


_CACHE: dict[tuple[int, tuple[float, ...], int], tuple[Scene, LocalScene]] = {}


def local_scene(scene: Scene) -> LocalScene:
    """The scene's LocalScene, cached per scene geometry (moving S or T keeps the cache)."""
    key = (id(scene.obstacles), tuple(scene.bounds), id(scene.links))
    hit = _CACHE.get(key)
    if hit is not None and hit[0].obstacles is scene.obstacles and hit[0].links is scene.links:
        return hit[1]
    out = _make_local(scene)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[key] = (scene, out)
    return out


def clear_cache() -> None:
    """Forget every cached LocalScene (a benchmark or test that times a build from scratch)."""
    _CACHE.clear()


def _make_local(scene: Scene) -> LocalScene:
    frame = Frame.of(scene.bounds)
    tol = tolerance(scene.bounds) / frame.scale
    xmin, ymin, xmax, ymax = scene.bounds
    lo = frame.local((xmin, ymin))
    hi = frame.local((xmax, ymax))
    bounds = (0.0, 0.0, float(hi[0] - lo[0]), float(hi[1] - lo[1]))
    obstacles = _snapped(frame, scene.obstacles, bounds, tol)
    merged, bridged = _close_gaps(obstacles, tol)
    links = None
    if scene.links is not None:
        arr = frame.local(np.asarray(scene.links, dtype=float).reshape(-1, 2, 2))
        links = tuple((tuple(a), tuple(b)) for a, b in arr.tolist())
    start = tuple(frame.local(scene.start).tolist())
    target = tuple(frame.local(scene.target).tolist())
    local = replace(scene, bounds=bounds, obstacles=tuple(merged), links=links,
                    start=start, target=target)
    return LocalScene(world=scene, frame=frame, scene=local, tol=tol, bridged=bridged)


def _snapped(frame: Frame, obstacles: Sequence[Polygon], bounds: tuple[float, ...], tol: float
             ) -> list[Polygon]:
    """The obstacles in the local frame (one vectorised transform), snapped to the walls where
    a vertex lies within tol of one."""
    if not obstacles:
        return []
    local = frame.local_geom(np.array(obstacles, dtype=object))
    xy, which = shapely.get_coordinates(local, return_index=True)
    xmin, ymin, xmax, ymax = bounds
    near = (np.abs(xy[:, 0] - xmin) <= tol) | (np.abs(xy[:, 0] - xmax) <= tol) | \
        (np.abs(xy[:, 1] - ymin) <= tol) | (np.abs(xy[:, 1] - ymax) <= tol)
    out = list(local)
    for i in np.unique(which[near]).tolist():
        out[i] = _snap_to_walls(out[i], bounds, tol)
    return out


def _snap_to_walls(poly: Polygon, bounds: tuple[float, ...], tol: float) -> Polygon:
    """Move vertices within ``tol`` of a wall onto it (a near-touch becomes a wall pinch)."""
    xmin, ymin, xmax, ymax = bounds
    c = np.asarray(poly.exterior.coords)
    out = c.copy()
    for axis, wall in ((0, xmin), (0, xmax), (1, ymin), (1, ymax)):
        near = np.abs(out[:, axis] - wall) <= tol
        out[near, axis] = wall
    if np.array_equal(out, c):
        return poly
    moved = Polygon(out)
    return orient(moved, sign=1.0) if moved.is_valid else poly


def _close_gaps(obstacles: list[Polygon], tol: float) -> tuple[list[Polygon], int]:
    """Join obstacles closer than ``tol`` (and not sharing an edge) with bridges.

    A bridge is the convex hull of both obstacles' parts near the contact (within a few tol),
    one per separate contact, so it fills the gap and nothing else. Groups of joined obstacles
    are merged into one polygon; obstacles that only share an edge stay as they are.
    """
    if len(obstacles) < 2:
        return obstacles, 0
    tree = shapely.STRtree(obstacles)
    left, right = tree.query(obstacles, predicate="dwithin", distance=tol)
    pairs = [(int(a), int(b)) for a, b in zip(left, right) if a < b]
    bridges: list[tuple[int, int, Polygon]] = []
    for a, b in pairs:
        pa, pb = obstacles[a], obstacles[b]
        touch = pa.intersection(pb)
        if not touch.is_empty and touch.length > 0 and not any(
                g.geom_type == "Point" for g in shapely.get_parts(touch)):
            continue  # a shared edge: closed already, and the union merges it
        r = 4 * tol
        near_a = pa.intersection(pb.buffer(r, quad_segs=2))
        near_b = pb.intersection(pa.buffer(r, quad_segs=2))
        near = shapely.unary_union([near_a, near_b])
        for comp in shapely.get_parts(near.buffer(r, quad_segs=2)):
            hull = near.intersection(comp).convex_hull
            if hull.geom_type == "Polygon" and not hull.is_empty:
                bridges.append((a, b, hull))
    if not bridges:
        return obstacles, 0
    # Union-find over bridged pairs, then one polygon per group.
    parent = list(range(len(obstacles)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, _ in bridges:
        parent[find(a)] = find(b)
    groups: dict[int, list[int]] = {}
    for i in range(len(obstacles)):
        groups.setdefault(find(i), []).append(i)
    extra: dict[int, list[Polygon]] = {}
    for a, _, hull in bridges:
        extra.setdefault(find(a), []).append(hull)
    out: list[Polygon] = []
    for root, members in sorted(groups.items(), key=lambda kv: kv[1][0]):
        if len(members) == 1 and root not in extra:
            out.append(obstacles[members[0]])
            continue
        union = shapely.unary_union([obstacles[i] for i in members] + extra.get(root, []))
        # A ring of bridged obstacles may enclose free space: the merged polygon keeps it as
        # a hole (the free-space model and the visibility graph read interior rings too).
        out += [orient(shapely.simplify(part, 0.0), sign=1.0)
                for part in shapely.get_parts(union)]
    return out, len(bridges)
