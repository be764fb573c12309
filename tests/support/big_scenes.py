"""Large legal scenes, made deterministically: shared by tests and benchmarks/load_speed.py.

Both generators give scenes that are valid by construction (no shapely search needed), so they
can be made at sizes where a placement loop would be slow: a star-shaped polygon with ``n``
vertices, and a forest of ``n`` small star-shaped obstacles, one per cell of a square grid.
"""

from __future__ import annotations

import math

import numpy as np


def star_polygon_scene(n: int, seed: int = 0) -> dict:
    """One simple polygon with ``n`` vertices (star-shaped about the field's centre).

    Vertices at increasing angles and random radii in [40, 80] m of a 200 m field, so the ring
    never crosses itself; S and T sit in the free corners.
    """
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
    # distinct angles: a repeated angle would put two vertices on one ray
    ang = np.unique(ang)
    while len(ang) < n:  # pragma: no cover - astronomically rare
        ang = np.unique(np.concatenate([ang, rng.uniform(0.0, 2.0 * math.pi, n - len(ang))]))
    r = rng.uniform(40.0, 80.0, n)
    pts = np.column_stack([100.0 + r * np.cos(ang), 100.0 + r * np.sin(ang)])
    return {"name": f"star-{n}", "description": f"one star-shaped polygon with {n} vertices",
            "bounds": [0, 0, 200, 200], "obstacles": [np.round(pts, 6).tolist()],
            "start": [5, 5], "target": [195, 195]}


def grid_forest_scene(n: int, seed: int = 0) -> dict:
    """``n`` small star-shaped obstacles (3..7 vertices), one per cell of a 10 m grid.

    Each obstacle stays at least 1 m inside its cell, so any two are at least 2 m apart; the
    cells of S (bottom-left) and T (top-right) are left empty.
    """
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n + 2))
    cell = 10.0
    cells = [(i, j) for j in range(side) for i in range(side)]
    cells = [c for c in cells if c not in ((0, 0), (side - 1, side - 1))][:n]
    obstacles = []
    for i, j in cells:
        k = int(rng.integers(3, 8))
        # evenly spread angles plus jitter keep the polygon simple and fat
        ang = np.linspace(0.0, 2.0 * math.pi, k, endpoint=False) + rng.uniform(0, 0.4, k)
        r = rng.uniform(2.5, 4.0, k)
        cx, cy = (i + 0.5) * cell, (j + 0.5) * cell
        pts = np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)])
        obstacles.append(np.round(pts, 4).tolist())
    size = side * cell
    return {"name": f"grid-forest-{n}", "description": f"{n} small obstacles on a grid",
            "bounds": [0, 0, size, size], "obstacles": obstacles,
            "start": [cell / 2, cell / 2], "target": [size - cell / 2, size - cell / 2]}
