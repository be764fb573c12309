"""S and T placed on free ground when a ROS map has none (``antlink serve map.yaml``, a map
uploaded in the viewer): the loader's :class:`~planner.scene.errors.MissingEndpoints` answered.

Default S and T (a map without ``start``/``target``): the map's free cells (as map_server
classifies them) that are more than a margin from every blocked cell and the border (2 % of
the field's longer side, less if no cell is left, always more than the robot radius); in the
largest connected piece of those, the two cell centres farthest apart (two farthest-point
sweeps from its top-left cell), S the left one. Deterministic: the same map gives the same S
and T, both in one connected piece of free ground with the margin's clearance, so a route
exists. A free room enclosed by walls counts (the loader keeps the room of S and T open).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.formats.load import load_scene
from planner.formats.rosmap import MAX_CELLS
from planner.scene.errors import MissingEndpoints, SceneError
from planner.scene.model import Scene

__all__ = ["load_with_endpoints", "map_free_cells", "free_endpoints", "placed_note", "MARGINS"]

MARGINS = (0.05, 0.02, 0.01)
"""Clearance of default S/T from obstacles and walls, as fractions of the size of the free
ground they are placed in, tried in turn until some is left."""

XY = tuple[float, float]


def _one_line(msg: str) -> SceneError:
    return SceneError(" ".join(msg.split()))


def load_with_endpoints(name_or_path: str | Path, *, radius: float | None = None,
                        start: Sequence[float] | None = None,
                        target: Sequence[float] | None = None,
                        unknown: str | None = None,
                        max_cells: int | None = None) -> tuple[Scene, tuple[str, ...]]:
    """:func:`planner.formats.load.load_scene`, except that a ROS map with no start or target (in
    its YAML or given) gets them placed on free ground (:func:`free_endpoints`).

    Returns the scene and the names of the end points placed (empty: none).

    Raises:
        SceneError: what the loader raises for anything else.
    """
    try:
        return load_scene(name_or_path, radius=radius, start=start, target=target,
                          unknown=unknown, max_cells=max_cells), ()
    except MissingEndpoints as exc:  # its cells read, no outline built yet
        missing, data = exc.missing, exc.data
        grid: Any = exc.grid  # a rosmap.MapGrid (errors.py, a leaf, cannot name the type)
    r = float(radius if radius is not None else data.get("radius", 0.0))
    keep_s = None if "start" in missing else (start if start is not None else data["start"])
    keep_t = None if "target" in missing else (target if target is not None else data["target"])
    s, t = free_endpoints(~grid.blocked, data["bounds"], r, start=keep_s, target=keep_t)
    scene = load_scene(name_or_path, radius=radius, start=s, target=t, unknown=unknown,
                       max_cells=max_cells)
    return scene, missing


def map_free_cells(yaml_path: str | Path, unknown: str | None = None,
                   max_cells: int = MAX_CELLS) -> Any:
    """The free cells of a ROS map (a boolean array, row 0 at the image's top), as the
    loader classifies them (:func:`planner.formats.rosmap.map_grid`).

    Raises:
        MapTooBig: an image of more than ``max_cells`` cells (from its header).
        SceneError: an unreadable YAML or image.
    """
    from planner.formats.rosmap import map_grid

    return ~map_grid(yaml_path, unknown=unknown, max_cells=max_cells).blocked


def free_endpoints(free: Any, bounds: Sequence[float], radius: float = 0.0, *,
                   start: Sequence[float] | None = None,
                   target: Sequence[float] | None = None) -> tuple[XY, XY]:
    """Two points on free ground far apart (see the module's docstring); a given ``start``
    or ``target`` is kept and the other placed as far from it as the free ground allows.

    ``free``: the map's free cells (:func:`map_free_cells`) over ``bounds``.

    Raises:
        SceneError: no free ground with more than ``radius`` clearance.
    """
    import numpy as np
    from scipy import ndimage

    h, w = free.shape
    xmin, ymin, xmax, ymax = map(float, bounds)
    res = (xmax - xmin) / w
    # distance (cells) from each free cell's centre to the nearest blocked cell or the border
    dist = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))[1:-1, 1:-1]
    # + 1.5 cells: the obstacles' outlines lie up to a cell off the blocked cells
    safe = dist > max(1.25 * radius / res, 2.0) + 1.5
    if not safe.any():
        raise _one_line(f"the map has no free ground for S and T with {max(radius, 2 * res):g} "
                      f"clearance; give --start X Y and --target X Y")
    labels, count = ndimage.label(safe)  # pieces connected with that clearance
    rows, cols = np.nonzero(safe)
    pts = np.column_stack([xmin + (cols + 0.5) * res, ymin + (h - 1 - rows + 0.5) * res])
    lab = labels[rows, cols]
    given = start if start is not None else target
    if given is not None:  # the piece holding the given point, else the nearest one
        g = np.asarray(given, dtype=float)
        piece = lab[int(np.argmin(np.hypot(*(pts - g).T)))]
    else:
        piece = int(np.argmax(np.bincount(lab, minlength=count + 1)[1:])) + 1
    inside = lab == piece
    pts, clear = pts[inside], dist[rows[inside], cols[inside]] * res
    size = float(np.ptp(pts, axis=0).max()) + res
    for frac in MARGINS:  # as far from walls as the piece's size allows
        roomy = clear >= frac * size
        if roomy.any():
            pts = pts[roomy]
            break

    def farthest(a: Any) -> Any:
        return pts[int(np.argmax(np.hypot(*(pts - a).T)))]

    digits = max(0, math.ceil(-math.log10(res / 4)))  # rounding moves a point < res / 4

    def nice(p: Any) -> XY:
        return (round(float(p[0]), digits) + 0.0, round(float(p[1]), digits) + 0.0)

    if given is not None:
        other = nice(farthest(np.asarray(given, dtype=float)))
        kept = (float(given[0]), float(given[1]))
        return (kept, other) if start is not None else (other, kept)
    b = farthest(pts[0])  # pts[0]: the top row's leftmost cell (deterministic)
    a = farthest(b)
    s, t = sorted((nice(a), nice(b)))
    return s, t


def placed_note(scene: Scene, which: Sequence[str]) -> str:
    """One sentence saying which end points were placed, and where."""
    where = {"start": f"S at ({_num(scene.start)})", "target": f"T at ({_num(scene.target)})"}
    return (f"{Path(scene.source).name} has no {' or '.join(which)}: placed "
            f"{' and '.join(where[k] for k in which)} on free ground far apart")


def _num(p: Sequence[float]) -> str:
    return ", ".join(f"{v:g}" for v in p)
