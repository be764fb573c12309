"""Small geometric helpers shared by the planner modules: predicates, tolerance, lengths."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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


def frozen(a: np.ndarray, dtype: type | None = None) -> np.ndarray:
    """A read-only copy of ``a`` (optionally cast), for the immutable results we hand out."""
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out
