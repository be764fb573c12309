"""The configuration space of a round robot: obstacles inflated by its radius, walls moved in.

A disc of radius R fits where its centre keeps R clearance from every obstacle and wall, so
planning for it is planning for a point in the *configuration scene*: every obstacle grown by R,
overlapping grown obstacles merged, the field shrunk by R on every side, the grown obstacles
clipped to it (:mod:`planner.scene.inflate` builds that geometry and says how it is grown).
Every consumer of :func:`planner.runs.problem.problem_for` plans on it; ``Problem.scene`` stays
the user's scene.

Radius 0 returns the scene itself (same object), so scenes without a radius are bit-identical.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from planner.scene.inflate import check_clearance, inflated
from planner.scene.model import Scene

__all__ = ["configuration_scene", "inflated_outlines", "clearance"]


def configuration_scene(scene: Scene) -> Scene:
    """The scene a point robot sees for a disc robot of radius ``scene.radius``.

    Obstacles inflated by R (round joins outside the arc, merged where they overlap, holes
    cut open), bounds moved in by R, no explicit links (the file's links were drawn for the
    real obstacles and cross the grown ones: the configuration scene builds its own), radius
    0. S and T are the scene's, checked for clearance. Radius 0 returns ``scene`` itself. The
    result remembers the real scene (``Scene.inflated_from``) for its S/T messages, and
    repeated calls on one scene object return one object.

    Raises:
        SceneError: S or T closer than R to an obstacle or a wall (one line naming it, R and
            the obstacle), or an inflated geometry the loader refuses (a bug or a degenerate
            corner case; one line).
    """
    if not scene.radius:
        return scene
    memo = scene.__dict__.get("_configuration_scene")
    if memo is not None:
        return memo
    inf = inflated(scene.source, scene.bounds, scene.obstacles, scene.radius)
    check_clearance(scene.source, scene.bounds, scene.obstacles, scene.radius, "start",
                    scene.start)
    check_clearance(scene.source, scene.bounds, scene.obstacles, scene.radius, "target",
                    scene.target)
    base = Scene(name=scene.name, description=scene.description, bounds=inf.bounds,
                 obstacles=inf.obstacles, start=scene.start, target=scene.target, links=None,
                 source=scene.source)
    out = base.with_endpoints(scene.start, scene.target)  # snaps S/T onto grown vertices
    object.__setattr__(out, "_inflated_from", scene)
    object.__setattr__(scene, "_configuration_scene", out)
    return out


def inflated_outlines(scene: Scene) -> tuple[Polygon, ...]:
    """The obstacles of :func:`configuration_scene`, to draw around the real ones (merged
    where grown obstacles overlap, clipped to the moved-in walls ``configuration_scene(scene)
    .bounds``); empty for radius 0."""
    if not scene.radius:
        return ()
    return inflated(scene.source, scene.bounds, scene.obstacles, scene.radius).obstacles


def clearance(scene: Scene, path: Sequence[Sequence[float]] | np.ndarray) -> float:
    """The smallest distance from a polyline to the scene's real obstacles and walls (for
    tests and reports: at least ``scene.radius`` for every planned path)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    line = shapely.LineString(pts) if len(pts) > 1 else Point(pts[0])
    best = math.inf
    if scene.obstacles:
        best = float(shapely.distance(np.array(scene.obstacles, dtype=object), line).min())
    xmin, ymin, xmax, ymax = scene.bounds
    walls = min(pts[:, 0].min() - xmin, xmax - pts[:, 0].max(), pts[:, 1].min() - ymin,
                ymax - pts[:, 1].max())
    return min(best, float(walls))
