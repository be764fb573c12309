"""The obstacles' rings as flat arrays, and the rounding key that orders link candidates.

Shared by the free-space build (``planner.freespace.build``: link ends snapped back onto the
file's vertices), the link candidates (``planner.freespace.links``) and the 180-degree rule
(``planner.freespace.prune``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon


def ring_coords(polys: Sequence[Polygon], holes: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Every ring's closed coordinates (polygon by polygon, its exterior and then its holes,
    as ``shapely.get_rings`` lists them; only exteriors without ``holes``) in one array, and a
    mask of the rows that close a ring (one vectorised call: a ring's ``coords`` costs ~10 us)."""
    if not len(polys):
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    arr = np.asarray(polys, dtype=object)
    rings = shapely.get_rings(arr) if holes else shapely.get_exterior_ring(arr)
    xy = shapely.get_coordinates(rings)
    closing = np.zeros(len(xy), dtype=bool)
    closing[np.cumsum(shapely.get_num_coordinates(rings)) - 1] = True
    return xy, closing


def ring_points(polys: Sequence[Polygon], holes: bool = True) -> np.ndarray:
    """The rings' vertices, closing points dropped (k, 2)."""
    xy, closing = ring_coords(polys, holes)
    return xy[~closing]


def ring_edges(polys: Sequence[Polygon]) -> np.ndarray:
    """Every ring's edges (k, 2, 2), in ring order."""
    xy, closing = ring_coords(polys)
    start = np.flatnonzero(~closing)
    return np.stack([xy[start], xy[start + 1]], axis=1) if len(start) else np.zeros((0, 2, 2))


def order_key(values: np.ndarray) -> np.ndarray:
    """Lengths or coordinates (local frame, within [0, 1]) rounded for ordering, so that
    values equal but for rounding (equal edges of a grid scene, say) tie the same way in a
    scaled or shifted copy of the scene."""
    return np.round(values, 9)
