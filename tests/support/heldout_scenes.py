"""Held-out scenes for the corridor search (issue 11): made here, never shipped or tuned on.

Two families, both deterministic in their seed:

* ``random_scene``: a field of random convex obstacles (rotated boxes, triangles, regular
  polygons) placed with shapely so that any two stay a clearance apart;
* ``city_scene``: a game-map-like grid of rectangular blocks (one to three street cells wide)
  separated by streets one cell wide, with some blocks missing (squares): many routes of nearly
  equal length, the hard case for a single corridor.

Each comes with random S/T queries (:func:`queries`) drawn in free space, far apart, so the
benchmark and the tests can ask several questions of one free space.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box


def random_scene(seed: int, count: int = 30, size: float = 200.0) -> dict:
    """``count`` random convex obstacles in a ``size`` square field (as a scene dict)."""
    rng = np.random.default_rng(seed)
    placed: list[Polygon] = []
    field = box(0, 0, size, size).buffer(-3.0)
    tries = 0
    while len(placed) < count and tries < 50 * count:
        tries += 1
        cx, cy = rng.uniform(0, size, 2)
        r = rng.uniform(0.03, 0.09) * size
        kind = int(rng.integers(3))
        if kind == 0:  # rotated box
            w, h = r * rng.uniform(0.4, 1.0), r * rng.uniform(0.4, 1.0)
            corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        else:  # triangle or regular-ish polygon
            k = 3 if kind == 1 else int(rng.integers(5, 8))
            ang = np.sort(rng.uniform(0, 2 * math.pi, k)) if k == 3 else \
                np.linspace(0, 2 * math.pi, k, endpoint=False)
            corners = r * np.column_stack([np.cos(ang), np.sin(ang)])
        t = rng.uniform(0, math.pi)
        rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        poly = Polygon(np.round(corners @ rot.T + [cx, cy], 3)).convex_hull
        if not isinstance(poly, Polygon) or poly.area < 1.0 or not field.contains(poly):
            continue
        if any(poly.distance(q) < 2.0 for q in placed):
            continue
        placed.append(poly)
    return _scene(f"random-{seed}", f"{len(placed)} random convex obstacles (held out)",
                  size, placed)


def city_scene(seed: int, blocks: int = 9, size: float = 200.0, missing: float = 0.2) -> dict:
    """A ``blocks`` x ``blocks`` grid of city blocks with streets between them (a game map)."""
    rng = np.random.default_rng(seed)
    pitch = size / blocks
    street = pitch * rng.uniform(0.2, 0.35)
    placed: list[Polygon] = []
    taken = np.zeros((blocks, blocks), dtype=bool)
    for j in range(blocks):
        for i in range(blocks):
            if taken[i, j] or rng.random() < missing:
                continue
            # some blocks span two grid cells (a long building): streets become dead ends
            w = 2 if i + 1 < blocks and not taken[i + 1, j] and rng.random() < 0.25 else 1
            h = 2 if w == 1 and j + 1 < blocks and not taken[i, j + 1] and rng.random() < 0.25 \
                else 1
            taken[i:i + w, j:j + h] = True
            x0, y0 = i * pitch + street / 2, j * pitch + street / 2
            placed.append(box(round(x0, 3), round(y0, 3), round(x0 + w * pitch - street, 3),
                              round(y0 + h * pitch - street, 3)))
    return _scene(f"city-{seed}", f"{len(placed)} city blocks (held out, game-map-like)",
                  size, placed)


def queries(scene: dict, count: int, seed: int) -> list[tuple[tuple[float, float],
                                                               tuple[float, float]]]:
    """``count`` (S, T) pairs in free space, at least half the field apart, clear of obstacles."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = scene["bounds"]
    obstacles = shapely.union_all([Polygon(p) for p in scene["obstacles"]])
    out: list[tuple[tuple[float, float], tuple[float, float]]] = []
    while len(out) < count:
        s, t = rng.uniform([x0, y0], [x1, y1], (2, 2)).round(3)
        if math.dist(s, t) < 0.5 * (x1 - x0):
            continue
        if min(obstacles.distance(Point(s)), obstacles.distance(Point(t))) < 1.0:
            continue
        if min(s.min() - x0, t.min() - y0, x1 - s.max(), y1 - t.max()) < 1.0:
            continue
        out.append(((float(s[0]), float(s[1])), (float(t[0]), float(t[1]))))
    return out


def _scene(name: str, description: str, size: float, polys: list[Polygon]) -> dict:
    obstacles = [[list(map(float, p)) for p in poly.exterior.coords[:-1]] for poly in polys]
    return {"name": name, "description": description, "bounds": [0, 0, size, size],
            "obstacles": obstacles, "start": [1.5, 1.5], "target": [size - 1.5, size - 1.5]}
