"""Small geometric helpers shared by the planner modules.

Everything that decides "is this segment free?" lives here so that link lines, graph edges,
the visibility graph and the tests all use the same predicates.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.prepared import prep

# DE-9IM: the segment's interior meets neither the interior nor the boundary of the other
# geometry. A segment may end on an obstacle (its endpoints are its boundary) but not graze it.
CLEAR_OF = "FF*******"
# Two segments that meet at most at endpoints of both.
ENDS_ONLY = "FF*F*****"


def tolerance(bounds: Sequence[float]) -> float:
    """Absolute length below which two points count as the same point.

    Relative to the field's extent, but never below what the coordinates' magnitude lets
    floating point resolve (a 2 m field placed at x = 5e5 still works).
    """
    xmin, ymin, xmax, ymax = bounds
    extent = max(xmax - xmin, ymax - ymin)
    magnitude = max(abs(xmin), abs(ymin), abs(xmax), abs(ymax))
    return max(1e-9 * extent, 1e-12 * magnitude)


def path_length(points: np.ndarray) -> float:
    """Euclidean length of a polyline given as (k, 2) points."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def segment_enters(obstacles: Iterable[Polygon], a: Sequence[float], b: Sequence[float]) -> bool:
    """True if the open segment a-b meets the interior of any obstacle."""
    seg = LineString([tuple(a), tuple(b)])
    return any(seg.relate_pattern(o, "T********") for o in obstacles)


def polyline_enters(obstacles: Sequence[Polygon], points: np.ndarray) -> bool:
    """True if any segment of the polyline meets the interior of any obstacle."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return False
    segs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
    for o in obstacles:
        p = prep(o)
        for s in segs:
            if p.intersects(s) and s.relate_pattern(o, "T********"):
                return True
    return False


def inside_bounds(bounds: Sequence[float], x: float, y: float, tol: float = 0.0) -> bool:
    """Closed-box membership test with a tolerance."""
    xmin, ymin, xmax, ymax = bounds
    return xmin - tol <= x <= xmax + tol and ymin - tol <= y <= ymax + tol
