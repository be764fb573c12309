"""The library face: :func:`plan` a path on a scene, get a :class:`Result`.

``plan`` runs the same pipeline as ``antlink solve`` (``planner.runs.pipeline.solve``), so its
numbers are the command's: ``plan("paper").length`` is ``antlink solve paper``'s colony length.
docs/api.md documents it with a runnable example.

It sits on the runs floor (``planner.runs``) and may import it and the floors below; the command
line (``planner.cli``) imports it, never the reverse.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.atomic import write_files
from planner.colony.params import ColonyParams, GridValue
from planner.formats.load import load_scene
from planner.runs.paths import (
    PATH_KINDS,
    clean_path,
    csv_text,
    geojson_feature,
    nav_path,
    path_file_text,
    path_format,
    path_properties,
)
from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict

if TYPE_CHECKING:
    from planner.runs.pipeline import Solution

__all__ = ["plan", "Result", "Optima", "result_from_solution"]

PLOT_HINT = "Result.plot needs matplotlib: pip install 'antlink[plot]'"


@dataclass(frozen=True)
class Optima:
    """The exact yardsticks of a result (lengths): ``grid_length`` (the best path on the
    colony's lambda grid ``grid``), ``corridor_length`` (any points on the Dijkstra route's
    link lines), ``best_corridor_length`` (the best of the corridors tried, ``corridors``),
    ``global_length`` (the shortest collision-free path: the visibility graph)."""

    grid: GridValue
    grid_length: float
    corridor_length: float
    best_corridor_length: float
    global_length: float


@dataclass(frozen=True, eq=False)
class Result:
    """A planned path and its yardsticks (see :func:`plan`). Paths are read-only ``(N, 2)``
    float arrays from S to T without repeated consecutive points (``planner.runs.paths.clean_path``;
    S == T gives the single point ``[S]``); empty ``(0, 2)`` when T is unreachable.

    Attributes:
        length: the colony's path length (``inf`` when unreachable, ``nan`` without a colony).
        path: the colony's path.
        dijkstra_length, dijkstra_path: the Dijkstra route over the link midpoints.
        global_path: the exact shortest path (its length: ``optimum.global_length``).
        optimum: the exact lengths (:class:`Optima`), None when unreachable.
        reachable: False when no path joins S and T.
        scene: the scene planned on (with this S, T and robot radius).
        start, target: S and T.
        seed: the colony's seed.
        params: every colony parameter used.
        data: the ``antlink solve --json`` object (plain lists and floats).
    """

    length: float
    path: np.ndarray
    dijkstra_length: float
    dijkstra_path: np.ndarray
    global_path: np.ndarray
    optimum: Optima | None
    reachable: bool
    scene: Scene = field(repr=False)
    start: tuple[float, float]
    target: tuple[float, float]
    seed: int
    params: ColonyParams = field(repr=False)
    data: dict[str, Any] = field(repr=False)

    def path_of(self, which: str = "colony") -> np.ndarray:
        """The path ``which`` is: ``"colony"``, ``"dijkstra"`` or ``"global"``.

        Raises:
            ValueError: for another name, or ``"colony"`` of a result planned without one.
        """
        if which == "colony":
            if self.reachable and math.isnan(self.length):
                raise ValueError("this result was planned without the colony (colony=False): "
                                 "take which='dijkstra' or 'global'")
            return self.path
        if which == "dijkstra":
            return self.dijkstra_path
        if which == "global":
            return self.global_path
        raise ValueError(f"which={which!r}: expected one of {', '.join(PATH_KINDS)}")

    def length_of(self, which: str = "colony") -> float:
        """The length of :meth:`path_of` ``(which)`` (``inf`` when unreachable)."""
        self.path_of(which)
        if not self.reachable:
            return math.inf
        if which == "colony":
            return self.length
        if which == "dijkstra":
            return self.dijkstra_length
        assert self.optimum is not None
        return self.optimum.global_length

    def _properties(self, which: str) -> dict[str, Any]:
        return path_properties(self.scene.name, which, self.length_of(which), self.scene.radius)

    def _drawable(self, which: str) -> np.ndarray:
        path = self.path_of(which)
        if not len(path):
            raise ValueError(f"no path from S {self.start} to T {self.target}: nothing to "
                             f"write")
        return path

    def to_geojson(self, which: str = "colony") -> dict[str, Any]:
        """A GeoJSON Feature: a LineString of the path (a Point when S == T), properties
        ``scene, which, length, radius, planner``.

        Raises:
            ValueError: unreachable T, or see :meth:`path_of`.
        """
        return geojson_feature(self._drawable(which), self._properties(which))

    def to_csv(self, which: str = "colony") -> str:
        """The path as CSV text: ``x,y`` then one row per point.

        Raises:
            ValueError: unreachable T, or see :meth:`path_of`.
        """
        return csv_text(self._drawable(which))

    def to_nav_path(self, frame_id: str = "map", which: str = "colony",
                    stamp: float = 0.0) -> dict[str, Any]:
        """A dict in the shape of ROS ``nav_msgs/Path``: ``header {frame_id, stamp {sec,
        nanosec}}``, ``poses[i] = {header, pose {position {x, y, z}, orientation {x, y, z,
        w}}}``, each orientation the yaw facing the next point (the last keeps the heading
        before it).

        Raises:
            ValueError: unreachable T, or see :meth:`path_of`.
        """
        return nav_path(self._drawable(which), frame_id, stamp)

    def save(self, filename: str | os.PathLike[str], which: str = "colony",
             frame_id: str = "map") -> Path:
        """Write the path to ``filename`` in the format its extension names (``.csv``,
        ``.geojson``/``.json``, ``.yaml``/``.yml`` for nav_msgs/Path), atomically: the file
        is whole or untouched (``antlink solve --path-out`` writes through this).

        Raises:
            planner.runs.paths.PathFormatError: for another extension (a ValueError).
            ValueError: unreachable T, or see :meth:`path_of`.
            OSError: the file cannot be written (naming it).
        """
        fmt = path_format(filename)
        text = path_file_text(self._drawable(which), fmt, scene_name=self.scene.name,
                              bounds=self.scene.bounds, which=which,
                              length=self.length_of(which), radius=self.scene.radius,
                              frame_id=frame_id)
        path = Path(filename)
        write_files({path: text.encode("utf-8")})
        return path

    def plot(self, ax: Any = None) -> Any:
        """Draw the scene's obstacles (and their outline grown by the robot radius), the
        Dijkstra, global and colony paths, S and T on a matplotlib axes (a new figure's when
        ``ax`` is None); returns the axes.

        Raises:
            ImportError: without matplotlib (``pip install 'antlink[plot]'``).
        """
        try:
            import matplotlib.pyplot as plt
        except ImportError as exc:
            raise ImportError(PLOT_HINT) from exc
        from planner.scene.cspace import inflated_outlines

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 6))
        for k, poly in enumerate(self.scene.obstacles):
            x, y = poly.exterior.xy
            ax.fill(x, y, color="0.6", edgecolor="0.3", label="obstacles" if k == 0 else None)
        for k, poly in enumerate(inflated_outlines(self.scene)):
            x, y = poly.exterior.xy
            ax.plot(x, y, color="0.45", lw=0.8, ls=":",
                    label="grown by the robot radius" if k == 0 else None)
        lines = [("dijkstra", "Dijkstra", dict(color="tab:blue", lw=1.2, ls="--")),
                 ("global", "global optimum", dict(color="tab:green", lw=1.2, ls="-.")),
                 ("colony", "colony", dict(color="tab:red", lw=2.2))]
        for which, label, style in lines:
            try:
                pts = self.path_of(which)
            except ValueError:
                continue  # planned without the colony
            if len(pts) > 1:
                ax.plot(pts[:, 0], pts[:, 1], label=f"{label} {self.length_of(which):.4g}",
                        **style)
        for name, (x, y) in (("S", self.start), ("T", self.target)):
            ax.plot([x], [y], "o", color="black", ms=6)
            ax.annotate(name, (x, y), textcoords="offset points", xytext=(5, 5))
        xmin, ymin, xmax, ymax = self.scene.bounds
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal")
        ax.set_title(f"{self.scene.name}: " + (f"colony {self.length:.4f}" if self.reachable
                                               else "no path"))
        ax.legend(loc="best", fontsize="small")
        return ax


def plan(scene: str | os.PathLike[str] | Scene, start: Sequence[float] | None = None,
         target: Sequence[float] | None = None, *, radius: float | None = None, seed: int = 0,
         colony: bool = True, **colony_params: Any) -> Result:
    """Plan a path on ``scene`` (a shipped scene's name, a scene file of any format, or a
    :class:`~planner.scene.model.Scene`): Dijkstra, the exact optima and the ant colony, as
    ``antlink solve`` does.

    Args:
        start, target: S and T (default: the scene's).
        radius: the robot's radius (default None: the scene's own, 0 if it has none; 0.0
            plans for a point robot even on a scene with a radius).
        seed: the colony's random seed.
        colony: False skips the colony (Dijkstra and the optima only).
        **colony_params: colony parameters by their declared names
            (``planner.colony.params.COLONY_PARAMS``: ``ants``, ``iterations``, ``alpha``, ``beta``,
            ``rho``, ``variant``, ``grid``, ``corridors``, ...).

    Returns:
        A :class:`Result`; an unreachable T gives ``reachable`` False and ``length`` inf
        (not an exception: it is an answer about the scene).

    Raises:
        ValueError: an unknown colony parameter, or a value out of its declared range (naming
            it and the range).
        planner.scene.errors.SceneError: an unknown or invalid scene, S or T inside an obstacle,
            outside the field or too close for the radius (a ValueError, one line).
    """
    from planner.runs.pipeline import solve

    params = ColonyParams().replace(seed=seed, **colony_params)  # checked by name and range
    the_scene = _scene(scene, start, target, radius)
    return result_from_solution(solve(the_scene, params, colony=colony), params)


def _scene(scene: str | os.PathLike[str] | Scene, start: Sequence[float] | None,
           target: Sequence[float] | None, radius: float | None) -> Scene:
    """The scene with the given S, T and radius (each None: the scene's own), validated in one
    step as the loader validates a file's overrides: a Scene object's with its ``to_dict``
    form, so new S/T are checked against the new radius, not the old one."""
    if not isinstance(scene, Scene):
        if not isinstance(scene, (str, os.PathLike)):
            raise TypeError(f"scene must be a name, a path or a Scene, got "
                            f"{type(scene).__name__}")
        return load_scene(os.fspath(scene), radius=radius, start=start, target=target)
    if start is None and target is None and radius in (None, scene.radius):
        return scene
    return scene_from_dict(scene.to_dict(), source=scene.source, radius=radius, start=start,
                           target=target)


def _array(points: Any, tol: float) -> np.ndarray:
    return clean_path(np.asarray(points, dtype=float).reshape(-1, 2), tol)


def result_from_solution(solution: Solution, params: ColonyParams) -> Result:
    """The :class:`Result` of a ``planner.runs.pipeline.solve`` run with ``params``."""
    from planner.geometry import tolerance

    data = solution.data
    scene = solution.prepared.scene
    tol = tolerance(scene.bounds)
    route = solution.prepared.route
    empty = _array([], tol)
    optimum = None
    length = dijkstra_length = math.inf
    path = dijkstra_path = global_path = empty
    if data["reachable"]:
        opt = data["optimum"]
        optimum = Optima(opt["grid"], opt["grid_length"], opt["corridor_length"],
                         opt["best_corridor_length"], opt["global_length"])
        dijkstra_length = float(data["dijkstra"]["length"])
        dijkstra_path = _array(data["dijkstra"]["path"], tol)
        global_path = _array(opt["global_path"], tol)
        aco = data.get("aco")
        length = float(aco["length"]) if aco else math.nan
        path = _array(aco["path"], tol) if aco else empty
    return Result(length=length, path=path, dijkstra_length=dijkstra_length,
                  dijkstra_path=dijkstra_path, global_path=global_path, optimum=optimum,
                  reachable=bool(data["reachable"]), scene=scene,
                  start=(float(route.start[0]), float(route.start[1])),
                  target=(float(route.target[0]), float(route.target[1])), seed=params.seed,
                  params=params, data=data)
