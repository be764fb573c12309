"""Scenes: the static world of a planning problem, an immutable value.

A :class:`Scene` is built validated: from a decoded file by
:func:`planner.scene.validate.scene_from_dict` (files are read by :mod:`planner.formats.load`),
and a copy with another start, target or robot radius is checked here like the file's values
(:mod:`planner.scene.checks`, :mod:`planner.scene.inflate`). Every failure raises
:class:`~planner.scene.errors.SceneError` with one line naming the file and the problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from shapely.geometry import Polygon, box

from planner.scene.checks import XY, check_point, check_radius
from planner.scene.inflate import check_clearance

Link = tuple[XY, XY]
"""An explicit link line: its two end points."""


@dataclass(frozen=True)
class Scene:
    """A bounded field with polygon obstacles, a start and a target.

    ``obstacles`` are counter-clockwise shapely polygons; ``links`` holds explicit free link
    lines from the file (``None`` means they are built automatically). ``radius`` is the
    robot's radius R: the planners work on :func:`planner.scene.cspace.configuration_scene` (the
    obstacles inflated by R, the walls moved in by R), so every path keeps R clearance.
    """

    name: str
    description: str
    bounds: tuple[float, float, float, float]
    obstacles: tuple[Polygon, ...]
    start: XY
    target: XY
    links: tuple[Link, ...] | None = None
    source: str = "<memory>"
    radius: float = 0.0

    @property
    def field(self) -> Polygon:
        """The field's rectangle."""
        return box(*self.bounds)

    @property
    def inflated_from(self) -> Scene | None:
        """For a configuration scene (:func:`planner.scene.cspace.configuration_scene`), the user's
        scene it was built from, so that its S/T checks can speak of the robot radius; else
        None. Kept outside the dataclass fields: a copy made with ``replace`` (a new S/T, the
        normalised frame) is no longer that configuration scene and forgets it."""
        return self.__dict__.get("_inflated_from")

    def with_endpoints(self, start: Sequence[float], target: Sequence[float]) -> Scene:
        """A copy with another start and target, validated like the file's (including the
        robot radius's clearance from obstacles and walls)."""
        real = self.inflated_from
        if real is not None:  # one-line messages about R and the real obstacle first
            real.with_endpoints(start, target)
        s = check_point(self.source, "start", start, self.bounds, self.obstacles)
        t = check_point(self.source, "target", target, self.bounds, self.obstacles)
        out = replace(self, start=s, target=t)
        if self.radius:
            check_clearance(self.source, self.bounds, self.obstacles, self.radius, "start", s)
            check_clearance(self.source, self.bounds, self.obstacles, self.radius, "target", t)
        return out

    def with_radius(self, radius: float) -> Scene:
        """A copy with another robot radius, validated like the file's ``radius``: finite,
        >= 0, smaller than half the field's shorter side, and S and T at least ``radius``
        from every obstacle and wall."""
        r = check_radius(self.source, radius, self.bounds)
        out = replace(self, radius=r)
        if r:
            check_clearance(self.source, self.bounds, self.obstacles, r, "start", self.start)
            check_clearance(self.source, self.bounds, self.obstacles, r, "target", self.target)
        return out

    def to_dict(self) -> dict[str, Any]:
        """The scene in the JSON file format (obstacles in counter-clockwise order)."""
        data: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "bounds": list(self.bounds),
            "obstacles": [[list(p) for p in o.exterior.coords[:-1]] for o in self.obstacles],
            "start": list(self.start),
            "target": list(self.target),
        }
        if self.links is not None:
            data["links"] = [[list(a), list(b)] for a, b in self.links]
        if self.radius:  # absent means 0: scenes without a robot radius keep their files
            data["radius"] = self.radius
        return data


