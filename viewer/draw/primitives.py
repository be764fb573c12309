"""Pure array helpers of the viewer's drawing: 2D geometry lifted to viser's 3D arrays.

No viser here: points, segments and colours in, numpy arrays out (``set_cloud`` only assigns
to a handle it is given), so each is testable on its own.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import shapely

from planner.runs.history import incoming_pheromone
from viewer.draw import colors


def lift(points2d: np.ndarray, z: float) -> np.ndarray:
    """(..., 2) -> (..., 3) at height z (viser wants float32 3D points)."""
    p = np.asarray(points2d, dtype=np.float32)
    out = np.empty(p.shape[:-1] + (3,), dtype=np.float32)
    out[..., :2] = p
    out[..., 2] = z
    return out


def polyline_segments(path: np.ndarray | None) -> np.ndarray:
    """(k, 2) polyline -> (k-1, 2, 2) segments; empty for None or fewer than 2 points."""
    if path is None:
        return np.zeros((0, 2, 2))
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        return np.zeros((0, 2, 2))
    return np.stack([p[:-1], p[1:]], axis=1)


def dash_segments(segments: np.ndarray, dash: float, gap: float) -> np.ndarray:
    """Split (L, 2, 2) segments into dashes of length ``dash`` separated by ``gap``.

    Dashes are what the paper's figure uses for free link lines; drawing them as many short
    segments in one node is the only way viser can dash a line.
    """
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    period = dash + gap
    a, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length > 1e-12
    a, d, length = a[keep], d[keep], length[keep]
    if not len(a):
        return np.zeros((0, 2, 2))
    # All links at once (forest: 464 links, ~0.1 s in a Python loop): dash k of a link starts
    # at k * period, as np.arange(0, length, period) would place it.
    counts = np.ceil(length / period).astype(np.int64)
    owner = np.repeat(np.arange(len(a)), counts)
    k = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    starts = k * period
    ends = np.minimum(starts + dash, length[owner])
    u = (d / length[:, None])[owner]
    return np.stack([a[owner] + starts[:, None] * u, a[owner] + ends[:, None] * u], axis=1)


def polygon_edges(polygons: Iterable[Any]) -> np.ndarray:
    """Boundary edges of shapely polygons' exteriors as (E, 2, 2) segments, polygon by
    polygon in ring order (all rings at once: forest's ~500 cells in ~1 ms, not ~10)."""
    arr = np.array(list(polygons), dtype=object)
    if not len(arr):
        return np.zeros((0, 2, 2))
    rings = shapely.get_exterior_ring(arr)
    xy = shapely.get_coordinates(rings)
    size = shapely.get_num_coordinates(rings)
    last = np.cumsum(size) - 1  # each ring's closing point: no edge starts there
    start = np.ones(len(xy), dtype=bool)
    start[last[size > 0]] = False
    idx = np.flatnonzero(start)
    return np.stack([xy[idx], xy[idx + 1]], axis=1)


def tour_segments(snap: Any, short: colors.Rgb, long: colors.Rgb
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Every ant's tour as segments, coloured from ``short`` (the iteration's shortest) to
    ``long``: (S, 2, 2) points and (S, 2, 3) colours."""
    tours = np.asarray(snap.tours, dtype=np.float64)
    if tours.ndim != 3 or tours.shape[1] < 2:
        return np.zeros((0, 2, 2)), np.zeros((0, 2, 3), np.uint8)
    segs = np.stack([tours[:, :-1], tours[:, 1:]], axis=2).reshape(-1, 2, 2)
    lengths = np.asarray(snap.lengths, dtype=np.float64).ravel()
    lo, hi = float(np.min(lengths)), float(np.max(lengths))
    t = (lengths - lo) / (hi - lo) if hi > lo else np.zeros_like(lengths)
    ant_cols = colors.blend(short, long, t)
    seg_cols = np.repeat(ant_cols, tours.shape[1] - 1, axis=0)
    return segs, np.repeat(seg_cols[:, None, :], 2, axis=1)


def walked_segments(tours: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Each ant's tour cut at ``fraction`` of its length: the (m * (n + 1), 2, 2) segments
    (those not reached yet have zero length) and the (m, 2) positions of the ants."""
    tours = np.asarray(tours, dtype=np.float64)
    if tours.ndim != 3 or tours.shape[1] < 2:
        return np.zeros((0, 2, 2)), np.zeros((0, 2))
    a, b = tours[:, :-1], tours[:, 1:]
    seg_len = np.hypot(*(b - a).transpose(2, 0, 1))  # (m, k)
    end = np.cumsum(seg_len, axis=1)
    start = end - seg_len
    walked = np.clip(fraction, 0.0, 1.0) * end[:, -1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(seg_len > 0, (walked - start) / seg_len, 1.0)
    t = np.clip(t, 0.0, 1.0)[..., None]
    tip = a + (b - a) * t
    segs = np.stack([a, tip], axis=2)  # (m, k, 2, 2)
    k = np.minimum((t[..., 0] > 0).sum(axis=1), tours.shape[1] - 1)  # segments begun
    idx = np.maximum(k - 1, 0)
    heads = tip[np.arange(len(tours)), idx]
    heads = np.where((k == 0)[:, None], tours[:, 0], heads)
    return segs.reshape(-1, 2, 2), heads


def pheromone_bars(points: np.ndarray, norm: np.ndarray, z0: float, height: float
                   ) -> np.ndarray:
    """Vertical bars (N, 2, 3) at ``points`` from ``z0`` up by ``norm * height`` (norm in
    [0, 1]: the pheromone relative to the current minimum and maximum)."""
    p = np.asarray(points, dtype=np.float32).reshape(-1, 2)
    h = np.clip(np.nan_to_num(np.asarray(norm, dtype=np.float32).ravel()), 0.0, 1.0)
    out = np.empty((len(p), 2, 3), np.float32)
    out[:, :, :2] = p[:, None, :]
    out[:, 0, 2] = z0
    out[:, 1, 2] = z0 + h * height
    return out


def set_cloud(handle: Any, points: np.ndarray, cols: np.ndarray) -> None:
    """Assign a point cloud's points and per-point colours.

    An empty cloud gets one uniform colour instead of an empty colour buffer: viser's client
    logs "Invalid color buffer length, got 0" for the latter.
    """
    if len(points) == 0:
        cols = np.asarray(colors.GROUND, np.uint8)
    handle.points = points
    handle.colors = cols


def pheromone_points(snap: Any, portals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Candidate points Q_i(lambda) of each crossed link and the pheromone arriving at each.

    The intensity of a point is the largest pheromone on the edges that enter it from the
    previous layer: it is what an ant standing one layer before sees. Block 0 of the colony's
    pheromone is ``G x G`` but only its row 0 (S) is ever used (``planner/colony/colony.py``).
    Shapes are read from the snapshot rather than assumed, so a grid per link works too.
    """
    portals = np.asarray(portals, dtype=np.float64).reshape(-1, 2, 2)
    grid = np.asarray(snap.grid_values, dtype=np.float64)
    n = len(portals)
    if n == 0 or grid.size == 0:
        return np.zeros((0, 2)), np.zeros(0)
    if grid.ndim == 1:
        grid = np.broadcast_to(grid, (n, grid.shape[0]))
    a = portals[:, 0][:, None, :]
    b = portals[:, 1][:, None, :]
    pts = a + (b - a) * grid[:, :, None]  # (n, G, 2)
    heat = getattr(snap, "heat_values", None)  # a replay frame carries them
    if heat is not None:
        return pts.reshape(-1, 2), np.asarray(heat, dtype=np.float64).ravel()
    pher = np.asarray(snap.pheromone, dtype=np.float64)
    if pher.ndim != 3:  # an unexpected layout: no values rather than a crash
        return pts.reshape(-1, 2), np.zeros(grid.size)
    values = incoming_pheromone(pher, n, grid.shape[1])
    return pts.reshape(-1, 2), values.ravel()
