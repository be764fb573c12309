"""Small geometric helpers shared by the planner modules: predicates, tolerance, lengths."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

# DE-9IM: the segment's interior meets neither the interior nor the boundary of the other
# geometry. A segment may end on an obstacle (its endpoints are its boundary) but not graze it.
CLEAR_OF = "FF*******"
# The same with the geometries swapped (polygon first, segment second).
CLEAR_OF_T = "F**F*****"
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


def split_polygons(blockers: Sequence[Polygon], most: int
               ) -> tuple[tuple[Polygon, ...], tuple[set[float], set[float]]]:
    """Every polygon cut into pieces of at most about ``most`` vertices, and the cut lines
    (x values, y values).

    Predicates against a 3000-vertex polygon cost 3000 vertices each; against its pieces,
    a few dozen. A segment's interior meets a polygon (interior or boundary) exactly when it
    meets one of the pieces; it meets the polygon's interior when it meets a piece's interior,
    except when it lies on a cut line, which callers check.
    """
    cuts: tuple[set[float], set[float]] = (set(), set())
    pieces: list[Polygon] = []
    for b in blockers:
        pieces += _split(b, most, cuts, 0)
    return tuple(pieces), cuts


def _split(poly: Polygon, most: int, cuts: tuple[set[float], set[float]], depth: int
           ) -> list[Polygon]:
    """Halve a polygon at its median vertex coordinate (between two vertices) until small."""
    n = len(poly.exterior.coords) + sum(len(r.coords) for r in poly.interiors)
    if n <= most or depth > 24:
        return [poly]
    xmin, ymin, xmax, ymax = poly.bounds
    axis = 0 if xmax - xmin >= ymax - ymin else 1
    values = np.unique(shapely.get_coordinates(poly)[:, axis])
    if len(values) < 2:
        return [poly]
    m = len(values) // 2
    cut = float((values[m - 1] + values[m]) / 2)
    cuts[axis].add(cut)
    pad = max(xmax - xmin, ymax - ymin)
    if axis == 0:
        halves = (shapely.box(xmin - pad, ymin - pad, cut, ymax + pad),
                  shapely.box(cut, ymin - pad, xmax + pad, ymax + pad))
    else:
        halves = (shapely.box(xmin - pad, ymin - pad, xmax + pad, cut),
                  shapely.box(xmin - pad, cut, xmax + pad, ymax + pad))
    out: list[Polygon] = []
    for h in halves:
        for part in shapely.get_parts(poly.intersection(h)):
            if part.geom_type == "Polygon" and part.area > 0:
                out += _split(part, most, cuts, depth + 1)
    return out
