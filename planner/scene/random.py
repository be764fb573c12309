"""Random scenes: non-overlapping convex obstacles with a clearance, S and T in free space.

``random_scene(n, seed)`` places ``n`` random convex polygons (3 to ``max_vertices`` vertices,
the convex hull of points on a circle of random radius) one after another, each at least
``clearance`` from every other obstacle and from the walls, and picks S and T in free space,
``clearance`` from everything and at least half the field's size apart. Because every obstacle
is an island with a gap of at least ``clearance`` all round it, the free space is connected:
there is always a path from S to T, and a robot of radius below ``clearance / 2`` passes every
gap. Everything random comes from one ``numpy.random.Generator`` made from ``seed``, so the
same arguments give the same scene (coordinates are rounded to 0.01 to keep files short; the
placement keeps the clearance after rounding).
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np
import shapely

from planner.scene.errors import MAX_OBSTACLES, SceneError
from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict

__all__ = ["random_scene", "MAX_RANDOM_OBSTACLES"]

MAX_RANDOM_OBSTACLES = MAX_OBSTACLES
_COVER = 0.25
"""Share of the field the obstacles cover on average (sequential placement stays far from
jamming there, so it needs few retries)."""
_ROUND = 0.01
_TRIES = 200
"""Candidate positions per obstacle before its size is halved."""


def random_scene(n: int, seed: int, *, bounds: tuple[float, float, float, float] =
                 (0.0, 0.0, 200.0, 200.0), clearance: float | None = None,
                 max_vertices: int = 7, name: str | None = None) -> Scene:
    """A random valid scene of ``n`` convex obstacles (see the module docstring).

    Args:
        n: number of obstacles, 0..``MAX_RANDOM_OBSTACLES``.
        seed: seed of the ``numpy.random.Generator`` (an int >= 0).
        bounds: the field.
        clearance: smallest gap between obstacles, and between obstacles and walls
            (default: 2 % of the field's longer side, 4 on the 200 x 200 field, or less
            for many obstacles: 0.6 of their mean circumradius).
        max_vertices: most vertices of one obstacle (3..32).

    Raises:
        SceneError: for arguments out of range, one line.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not (
            0 <= n <= MAX_RANDOM_OBSTACLES):
        raise SceneError(f"random scene: the number of obstacles must be an integer "
                         f"0..{MAX_RANDOM_OBSTACLES}, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SceneError(f"random scene: the seed must be an integer >= 0, got {seed!r}")
    if not isinstance(max_vertices, int) or not 3 <= max_vertices <= 32:
        raise SceneError(f"random scene: max_vertices must be 3..32, got {max_vertices!r}")
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    size = max(xmax - xmin, ymax - ymin)
    if not (xmin < xmax and ymin < ymax and math.isfinite(size)):
        raise SceneError(f"random scene: bad bounds {list(bounds)}")
    area = (xmax - xmin) * (ymax - ymin)
    # mean circumradius so that n polygons (about 0.6 of their circle each) cover _COVER
    r_mean = math.sqrt(_COVER * area / (max(n, 1) * math.pi * 0.6))
    r_mean = min(r_mean, 0.2 * min(xmax - xmin, ymax - ymin))
    gap = min(0.02 * size, 0.6 * r_mean) if clearance is None else float(clearance)
    if not (0 < gap < 0.25 * min(xmax - xmin, ymax - ymin)):
        raise SceneError(f"random scene: clearance must be > 0 and below a quarter of the "
                         f"field's shorter side, got {clearance!r}")
    rng = np.random.default_rng(int(seed))
    need = gap + 2 * _ROUND  # keeps the clearance after rounding both polygons
    grid: dict[tuple[int, int], list[int]] = defaultdict(list)
    cell = 2 * 1.5 * r_mean + need
    placed: list[shapely.Polygon] = []
    rings: list[list[list[float]]] = []
    while len(placed) < n:
        scale = 1.0
        for attempt in range(_TRIES * 8):
            if attempt and attempt % _TRIES == 0:
                scale *= 0.5  # a crowded field: try smaller
            candidate = _candidate(rng, r_mean * scale, max_vertices,
                                   (xmin, ymin, xmax, ymax), need)
            if candidate is None:
                continue
            poly, ring = candidate
            cx, cy = poly.centroid.x, poly.centroid.y
            key = (int((cx - xmin) // cell), int((cy - ymin) // cell))
            near = [placed[i] for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                    for i in grid.get((key[0] + dx, key[1] + dy), ())]
            if near and shapely.dwithin(np.array(near, dtype=object), poly, need).any():
                continue
            grid[key].append(len(placed))
            placed.append(poly)
            rings.append(ring)
            break
        else:
            raise SceneError(f"random scene: could not place obstacle {len(placed) + 1} of "
                             f"{n} with clearance {gap:g} (the field is full: use fewer "
                             f"obstacles or a smaller clearance)")
    start, target = _endpoints(rng, placed, (xmin, ymin, xmax, ymax), need, size)
    label = name or f"random-{n}-{seed}"
    data: dict[str, Any] = {"name": label,
            "description": f"{n} random convex obstacles at least {gap:g} apart and from the "
                           f"walls (antlink scenes new --random {n} --seed {seed}).",
            "bounds": [xmin, ymin, xmax, ymax], "obstacles": rings,
            "start": start, "target": target}
    return scene_from_dict(data, source=label)


def _candidate(rng: np.random.Generator, r_mean: float, max_vertices: int,
               bounds: tuple[float, float, float, float],
               margin: float) -> tuple[shapely.Polygon, list[list[float]]] | None:
    """A random convex polygon inside the field, ``margin`` from the walls (or None)."""
    xmin, ymin, xmax, ymax = bounds
    r = r_mean * rng.uniform(0.5, 1.5)
    k = int(rng.integers(3, max_vertices + 1))
    angles = np.sort(rng.uniform(0, 2 * math.pi, k))
    radii = r * rng.uniform(0.7, 1.0, k)
    lo = np.array([xmin + margin + r, ymin + margin + r])
    hi = np.array([xmax - margin - r, ymax - margin - r])
    if (lo >= hi).any():
        return None
    centre = rng.uniform(lo, hi)
    pts = centre + np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    pts = np.round(pts, 2)
    hull = shapely.convex_hull(shapely.multipoints(pts))
    if hull.geom_type != "Polygon" or hull.area < 0.05 * r * r:
        return None  # too flat: all points nearly on one side
    hull = shapely.Polygon(np.round(np.asarray(hull.exterior.coords), 2))
    if not hull.is_valid:
        return None
    ring = [[float(x), float(y)] for x, y in hull.exterior.coords[:-1]]
    return hull, ring


def _endpoints(rng: np.random.Generator, placed: list[shapely.Polygon],
               bounds: tuple[float, float, float, float], need: float,
               size: float) -> tuple[list[float], list[float]]:
    """S and T in free space, ``need`` from everything, at least half the size apart."""
    xmin, ymin, xmax, ymax = bounds
    obstacles = np.array(placed, dtype=object)
    tree = shapely.STRtree(obstacles) if placed else None

    def free(p: np.ndarray) -> bool:
        if tree is None:
            return True
        return not len(tree.query(shapely.Point(p), predicate="dwithin", distance=need))

    lo = np.array([xmin + need, ymin + need])
    hi = np.array([xmax - need, ymax - need])
    best = None
    for _ in range(2000):
        s, t = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if not (free(s) and free(t)):
            continue
        d = float(np.hypot(*(s - t)))
        if best is None or d > best[0]:
            best = (d, s, t)
        if d >= 0.5 * size:
            break
    if best is None:  # pragma: no cover - 25 % cover leaves most points free
        raise SceneError("random scene: found no free start and target")
    _, s, t = best
    return ([float(v) for v in np.round(s, 2)],
            [float(v) for v in np.round(t, 2)])
