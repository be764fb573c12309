"""A decoded scene (the antlink JSON form, a dict) validated into a :class:`Scene`.

Every validation failure raises :class:`SceneError` with one line that names the file, the
field, obstacle or vertex, and the problem, so the CLI can print it as is. Obstacle and vertex
numbers in messages are 1-based, as a user counts them in the file. Every reader of
:mod:`planner.formats` ends here, so one set of checks, limits and messages serves all formats.

The loader scales: every check is linear or uses an STRtree (no pair loops over vertices or
obstacles), and the sizes it accepts are bounded by the ``MAX_*`` limits
(:mod:`planner.scene.errors`), so a file cannot make it run for minutes or exhaust memory.
Coordinates are accepted in the range of ``docs/scene-format.md``; sizes (areas, widths) are
measured in the field's normalised frame (lower-left corner at 0, longest side 1), so nothing
overflows inside that range (:mod:`planner.scene.obstacles`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from planner.geometry import CLEAR_OF, ENDS_ONLY, tolerance
from planner.jsonfile import quote
from planner.scene.checks import check_bounds, check_numbers, check_point, check_text, kind_of
from planner.scene.errors import (
    MAX_DESCRIPTION,
    MAX_LINKS,
    MAX_NAME,
    MAX_OBSTACLES,
    MAX_TOTAL_VERTICES,
    SceneError,
    fmt_point,
)
from planner.scene.model import Link, Scene
from planner.scene.obstacles import BATCH, check_obstacles

__all__ = ["scene_from_dict"]

_KEYS = {"name", "description", "bounds", "obstacles", "start", "target", "links", "radius"}
_IGNORED = {"results"}  # the viewer's export stores its run here; the loader ignores it


def scene_from_dict(data: Any, source: str = "<memory>", *, radius: float | None = None,
                    start: Sequence[float] | None = None,
                    target: Sequence[float] | None = None) -> Scene:
    """Validate a decoded JSON scene and build a :class:`Scene` (``radius``, ``start`` and
    ``target`` replace the data's when given)."""
    if not isinstance(data, dict):
        raise SceneError(f"{source}: the scene must be a JSON object, got {kind_of(data)}")
    overrides: dict[str, Any] = {k: list(v) for k, v in (("start", start), ("target", target))
                                 if v is not None}
    if radius is not None:
        overrides["radius"] = radius
    if overrides:
        data = {**data, **overrides}
    unknown = sorted(str(k) for k in set(data) - _KEYS - _IGNORED)
    if unknown:
        shown = ", ".join(quote(k) for k in unknown[:5]) + (", ..." if len(unknown) > 5 else "")
        raise SceneError(f"{source}: unknown field(s) {shown}")
    for key in ("name", "bounds", "obstacles", "start", "target"):
        if key not in data:
            raise SceneError(f"{source}: missing field '{key}'")
    name = check_text(source, "name", data["name"], MAX_NAME, multiline=False)
    if not name.strip():
        raise SceneError(f"{source}: field 'name' must be a non-empty string")
    description = check_text(source, "description", data.get("description", ""), MAX_DESCRIPTION,
                             multiline=True)

    bounds = check_bounds(source, data["bounds"])

    raw = data["obstacles"]
    if not isinstance(raw, list):
        raise SceneError(f"{source}: field 'obstacles' must be a list of polygons, "
                         f"got {kind_of(raw)}")
    if len(raw) > MAX_OBSTACLES:
        raise SceneError(f"{source}: {len(raw)} obstacles, more than the limit of "
                         f"{MAX_OBSTACLES}")
    total = sum(len(o) if isinstance(o, list) else 0 for o in raw)
    if total > MAX_TOTAL_VERTICES:
        raise SceneError(f"{source}: {total} obstacle vertices in all, more than the limit of "
                         f"{MAX_TOTAL_VERTICES}")
    obstacles = check_obstacles(source, bounds, raw)

    start = check_point(source, "start", data["start"], bounds, obstacles)
    target = check_point(source, "target", data["target"], bounds, obstacles)

    links = None
    if "links" in data:
        links = _links(source, data["links"], bounds, obstacles)
    # Whether explicit links cut the free space into convex cells is checked where the cells
    # are built (planner.freespace.build.build_free_space raises the same one-line SceneError), so
    # the loader does not depend on the free-space model.
    scene = Scene(name=name, description=description, bounds=bounds, obstacles=obstacles,
                  start=start, target=target, links=links, source=source)
    if "radius" in data:
        scene = scene.with_radius(data["radius"])
    return scene


def _links(source: str, raw: Any, bounds: tuple[float, ...],
           obstacles: tuple[Polygon, ...]) -> tuple[Link, ...]:
    if not isinstance(raw, list):
        raise SceneError(f"{source}: field 'links' must be a list of [[x, y], [x, y]], "
                         f"got {kind_of(raw)}")
    if len(raw) > MAX_LINKS:
        raise SceneError(f"{source}: {len(raw)} links, more than the limit of {MAX_LINKS}")
    field = box(*bounds)
    tol = tolerance(bounds)
    out: list[Link] = []
    for k, item in enumerate(raw, 1):
        where = f"link {k}"
        if not isinstance(item, list) or len(item) != 2:
            raise SceneError(f"{source}: {where} must be [[x, y], [x, y]]")
        a = tuple(check_numbers(source, f"{where}, end A", item[0], 2))
        b = tuple(check_numbers(source, f"{where}, end B", item[1], 2))
        if math.dist(a, b) <= tol:
            raise SceneError(f"{source}: {where} has zero length")
        out.append((a, b))  # type: ignore[arg-type]
    if not out:
        return ()
    ends = np.array(out, dtype=float)  # (L, 2, 2)
    flat = ends.reshape(-1, 2)
    xmin, ymin, xmax, ymax = bounds
    outside = ((flat[:, 0] < xmin) | (flat[:, 0] > xmax) | (flat[:, 1] < ymin)
               | (flat[:, 1] > ymax))
    points = shapely.points(flat)
    on_wall = shapely.distance(field.exterior, points) <= tol
    on_obstacle = np.zeros(len(flat), dtype=bool)
    if obstacles:
        tree = shapely.STRtree(np.array([o.exterior for o in obstacles], dtype=object))
        hit, _ = tree.query(points, predicate="dwithin", distance=tol)
        on_obstacle[hit] = True
    bad_end = outside | ~(on_wall | on_obstacle)
    segs = shapely.linestrings(ends)
    along_wall = ~shapely.relate_pattern(segs, field, "T********")
    obst = np.array(obstacles, dtype=object)
    obst_tree = shapely.STRtree(obst) if obstacles else None
    link_tree = shapely.STRtree(segs)
    # Report the first problem in file order, as a sequential check would, a batch of links at
    # a time (a file of identical links stops at link 2, not after 10**8 pairs).
    for start in range(0, len(out), BATCH):
        crosses = _first_bad(obst_tree, obst, segs, ends, start, CLEAR_OF)
        crossing = _first_bad(link_tree, segs, segs, ends, start, ENDS_ONLY, lower=True)
        for k in range(start, min(len(out), start + BATCH)):
            for e in (0, 1):
                j = 2 * k + e
                if bad_end[j]:
                    p = flat[j]
                    end = "AB"[e]
                    if outside[j]:
                        raise SceneError(f"{source}: link {k + 1}, end {end} {fmt_point(p)} lies "
                                         f"outside the bounds")
                    raise SceneError(f"{source}: link {k + 1}, end {end} {fmt_point(p)} is neither "
                                     f"on an obstacle nor on a wall")
            if k in crosses:
                a, b = out[k]
                raise SceneError(f"{source}: link {k + 1} {fmt_point(a)}-{fmt_point(b)} crosses "
                                 f"obstacle {crosses[k] + 1}")
            if along_wall[k]:
                raise SceneError(f"{source}: link {k + 1} runs along a wall")
            if k in crossing:
                raise SceneError(f"{source}: link {k + 1} crosses link {crossing[k] + 1}")
    return tuple(out)


def _first_bad(tree: shapely.STRtree | None, others: np.ndarray, segs: np.ndarray,
               ends: np.ndarray, start: int, pattern: str, lower: bool = False
               ) -> dict[int, int]:
    """For each link of the batch at ``start``, the first of ``others`` (by index) it meets
    without matching the DE-9IM ``pattern``; with ``lower`` (``others`` are the links) only
    earlier links count."""
    if tree is None:
        return {}
    # Links that share an end (a fan) have overlapping boxes by the thousand: for them the
    # plain box query and the shared-end filter below are far cheaper than GEOS predicates.
    left, right = tree.query(segs[start:start + BATCH],
                             predicate=None if lower else "intersects")
    left = left + start
    if lower:
        keep = right < left
        left, right = left[keep], right[keep]
        # Two links from one common end that are not collinear meet only there: skip GEOS.
        a, b = ends[left], ends[right]
        shared = np.zeros(len(left), dtype=bool)
        for i in (0, 1):
            for j in (0, 1):
                shared |= (a[:, i] == b[:, j]).all(axis=1)
        da, db = a[:, 1] - a[:, 0], b[:, 1] - b[:, 0]
        collinear = da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0] == 0
        keep = ~shared | collinear
        left, right = left[keep], right[keep]
    bad = ~shapely.relate_pattern(segs[left], others[right], pattern)
    out: dict[int, int] = {}
    for k, j in zip(left[bad].tolist(), right[bad].tolist()):
        if k not in out or j < out[k]:
            out[k] = j
    return out
