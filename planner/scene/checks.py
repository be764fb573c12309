"""Plain-value checks below the Scene: numbers, text, bounds, the robot radius, a point.

Each takes the value as decoded from a file (or given by a caller) and the ``source`` that
names it, and returns it checked (floats, a tuple) or raises :class:`SceneError` with one line
naming the field and the problem. The Scene (:mod:`planner.scene.model`: a new start, target or
radius), the loader (:mod:`planner.scene.validate`) and the readers of :mod:`planner.formats`
share them, so a value is refused alike wherever it comes from. Imports only the leaves below
the scene (errors, geometry, jsonfile).
"""

from __future__ import annotations

import json
import math
import unicodedata
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from planner.geometry import tolerance
from planner.jsonfile import HugeNumber, number_text
from planner.scene.errors import (
    MAX_COORD,
    MAX_OFFSET,
    MIN_SIZE,
    SceneError,
    fmt_list,
    fmt_num,
    fmt_point,
)

__all__ = ["XY", "NUMBER", "kind_of", "is_short", "check_numbers", "check_text", "check_bounds",
           "check_radius", "check_point"]

XY = tuple[float, float]
"""A point: (x, y)."""


NUMBER = (int, float)
"""The types a JSON number decodes to (``bool`` is refused apart: it is an ``int``)."""


def kind_of(value: Any) -> str:
    """What a decoded JSON value is, for a message: ``a number``, ``an object``, ``null``, ..."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return "a number"
    return {dict: "an object", list: "a list", tuple: "a list", str: "a string",
            bool: "a boolean", type(None): "null"}.get(type(value), f"a {type(value).__name__}")


def is_short(value: Any) -> bool:
    """Whether a decoded JSON value is short enough to quote in a message as JSON."""
    if isinstance(value, (list, dict)) and len(value) > 8:
        return False
    try:
        return len(json.dumps(value)) < 60
    except (TypeError, ValueError, RecursionError):
        return False


def check_numbers(source: str, what: str, value: Any, count: int) -> list[float]:
    """``count`` finite numbers (a point, the bounds) within ``MAX_COORD``, as floats."""
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise SceneError(f"{source}: {what} must be a list of {count} numbers, got "
                         f"{json.dumps(value) if is_short(value) else kind_of(value)}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, NUMBER):
            raise SceneError(f"{source}: {what} must hold numbers, got "
                             f"{json.dumps(v) if is_short(v) else kind_of(v)}")
        if isinstance(v, HugeNumber) or (math.isfinite(v) and abs(v) > MAX_COORD):
            raise SceneError(f"{source}: {what} holds {number_text(v)}, outside the accepted "
                             f"coordinate range |c| <= {MAX_COORD:g}")
        if not math.isfinite(v):
            raise SceneError(f"{source}: {what} holds a non-finite number ({v})")
        out.append(float(v))
    return out


def check_text(source: str, key: str, value: Any, limit: int, multiline: bool) -> str:
    """A printable string field: no control characters (``multiline`` allows newline and
    tab), no unpaired surrogates, at most ``limit`` characters."""
    if not isinstance(value, str):
        what = "a non-empty string" if key == "name" else "a string"
        raise SceneError(f"{source}: field '{key}' must be {what}, got {kind_of(value)}")
    if len(value) > limit:
        raise SceneError(f"{source}: field '{key}' has {len(value)} characters, more than the "
                         f"limit of {limit}")
    allowed = "\n\t" if multiline else ""
    for pos, ch in enumerate(value):
        if ch in allowed or (ch.isascii() and ch.isprintable()):
            continue
        cat = unicodedata.category(ch)
        if cat in ("Cc", "Cs"):
            what = "an unpaired surrogate" if cat == "Cs" else "a control character"
            raise SceneError(f"{source}: field '{key}' holds {what} "
                             f"{ascii(ch)[1:-1]} at character {pos + 1} (only printable text)")
    return value


def check_bounds(source: str, raw: Any) -> tuple[float, float, float, float]:
    """The field ``[xmin, ymin, xmax, ymax]``: not empty, at least ``MIN_SIZE`` across and
    at most ``MAX_OFFSET`` times its size from the origin."""
    bounds = tuple(check_numbers(source, "bounds", raw, 4))
    xmin, ymin, xmax, ymax = bounds
    shown = fmt_list(bounds)
    if not (xmin < xmax and ymin < ymax):
        raise SceneError(f"{source}: field 'bounds' must be [xmin, ymin, xmax, ymax] with "
                         f"xmin < xmax and ymin < ymax, got {shown}")
    width, height = xmax - xmin, ymax - ymin
    if min(width, height) < MIN_SIZE:
        side = "width" if width < MIN_SIZE else "height"
        raise SceneError(f"{source}: field 'bounds' {shown}: {side} "
                         f"{min(width, height):g} is below the smallest accepted size "
                         f"{MIN_SIZE:g}")
    size = max(width, height)
    far = max(abs(v) for v in bounds)
    if far > MAX_OFFSET * size:
        raise SceneError(f"{source}: field 'bounds' {shown}: the field is {size:g} across but "
                         f"reaches {far:g} from the origin, more than {MAX_OFFSET:g} times its "
                         f"size (too few digits left for its geometry); shift the scene "
                         f"toward the origin")
    return bounds  # type: ignore[return-value]


def check_radius(source: str, value: Any, bounds: tuple[float, ...]) -> float:
    """The robot radius: a finite number >= 0 that leaves room in the field."""
    if isinstance(value, bool) or not isinstance(value, NUMBER):
        raise SceneError(f"{source}: the robot radius ('radius') must be a number >= 0, got "
                         f"{json.dumps(value) if is_short(value) else kind_of(value)}")
    if isinstance(value, HugeNumber) or not math.isfinite(value):
        raise SceneError(f"{source}: the robot radius ('radius') must be a finite number >= 0, "
                         f"got {number_text(value)}")
    r = float(value)
    if r < 0:
        raise SceneError(f"{source}: the robot radius ('radius') must be >= 0, got {fmt_num(r)}")
    side = min(bounds[2] - bounds[0], bounds[3] - bounds[1])
    if 2 * r >= side:
        raise SceneError(f"{source}: robot radius {fmt_num(r)} is too large for the field "
                         f"{fmt_list(bounds)}: it must be below half its shorter side "
                         f"({fmt_num(side / 2)})")
    return r + 0.0  # -0.0 is 0


def check_point(source: str, what: str, value: Any, bounds: tuple[float, ...],
                obstacles: Sequence[Polygon]) -> XY:
    """A start or target (``what``): two numbers inside ``bounds`` and outside every obstacle;
    within the tolerance of an obstacle's vertex it is snapped onto that vertex."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    x, y = check_numbers(source, what, value, 2)
    xmin, ymin, xmax, ymax = bounds
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise SceneError(f"{source}: {what} {fmt_point((x, y))} lies outside the bounds "
                         f"{fmt_list(bounds)}")
    if not obstacles:
        return (x, y)
    pt = Point(x, y)
    tol = tolerance(bounds)
    # Only obstacles within tol of the point matter (inside or near the boundary).
    near = np.flatnonzero(shapely.dwithin(np.array(obstacles, dtype=object), pt, tol))
    for i in near.tolist():
        o = obstacles[i]
        if o.exterior.distance(pt) <= tol:
            # Within rounding of a vertex: snap onto it, so that paths leaving along the
            # obstacle's edges are exactly on them rather than 1e-12 inside.
            for vx, vy in o.exterior.coords[:-1]:
                if math.dist((vx, vy), (x, y)) <= tol:
                    return (float(vx), float(vy))
        elif o.contains(pt):
            raise SceneError(f"{source}: {what} {fmt_point((x, y))} lies inside obstacle {i + 1}")
    return (x, y)
