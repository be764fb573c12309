"""Shared test helpers: scene construction and geometric checks built on shapely."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString

from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenes" / "paper.json"


def paper_dict() -> dict:
    """The paper scene as a plain dict (a fresh copy each call)."""
    return json.loads(PAPER.read_text())


def make_scene(obstacles, start=(1, 1), target=(9, 9), bounds=(0, 0, 10, 10), links=None,
               name="t") -> Scene:
    """A scene from plain lists, validated like a file."""
    data = {"name": name, "bounds": list(bounds), "obstacles": obstacles,
            "start": list(start), "target": list(target)}
    if links is not None:
        data["links"] = links
    return scene_from_dict(data, source="test.json")


def enters_obstacle(scene: Scene, a, b) -> bool:
    """True if the segment a-b reaches more than rounding (1e-9 of the field) into an obstacle.

    Points computed on a link line are exact only to the last bit, so a path that grazes a
    vertex may dip 1e-14 inside it; that is not a collision.
    """
    depth = 1e-9 * max(scene.bounds[2] - scene.bounds[0], scene.bounds[3] - scene.bounds[1])
    seg = LineString([tuple(a), tuple(b)])
    for o in scene.obstacles:
        core = o.buffer(-depth)
        if core.is_empty:
            continue
        if seg.length == 0:
            if core.contains(shapely.Point(a)):
                return True
        elif seg.relate_pattern(core, "T********"):
            return True
    return False


def path_is_free(scene: Scene, path) -> bool:
    """Every segment of the path stays out of obstacle interiors and inside the bounds."""
    pts = np.asarray(path, dtype=float)
    xmin, ymin, xmax, ymax = scene.bounds
    eps = 1e-9 * max(abs(v) for v in scene.bounds + (1.0,))
    if not (np.all(pts[:, 0] >= xmin - eps) and np.all(pts[:, 0] <= xmax + eps)
            and np.all(pts[:, 1] >= ymin - eps) and np.all(pts[:, 1] <= ymax + eps)):
        return False
    return not any(enters_obstacle(scene, a, b) for a, b in zip(pts[:-1], pts[1:]))


def polyline_length(path) -> float:
    pts = np.asarray(path, dtype=float)
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
