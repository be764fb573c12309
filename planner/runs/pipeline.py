"""The one planning pipeline: scene -> configuration scene -> free space -> route ->
yardsticks (grid, corridor, global optima) -> colonies (one per corridor).

Every front end goes through these functions, so that a number printed by ``antlink solve``,
stored by ``antlink sweep``, shown by the viewer or returned by :func:`planner.plan` is the
same number:

* :func:`free_space_for` (scene -> configuration scene -> MAKLINK free space): ``solve``,
  ``sweep``'s scenes, :func:`planner.plan` and the viewer (``planner.runs.problem.problem_for``);
* :func:`prepare` (free space + S/T -> :class:`~planner.search.route.Route`): ``solve``, ``plan``,
  ``sweep``;
* :func:`colony_obstacles` (scene -> the configuration scene's obstacles, no free space):
  ``sweep``'s workers, which get the route's portals from their parent;
* :func:`grid_yardstick` (the best path the colony's lambda grid holds, kept by the route):
  ``solve``, ``plan``, every row of ``sweep`` and the viewer's stats;
* :func:`run_colonies` (the colony on K corridors, K = 1 the paper's single colony):
  ``solve``, ``plan`` and ``sweep``'s workers;
* :func:`solve` (all of it, as the ``antlink solve --json`` object): ``solve`` and ``plan``.

The viewer steps the same Route and colonies one iteration at a time (``planner.runs.run``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from planner.colony.params import ColonyParams, GridValue
    from planner.freespace.build import FreeSpace
    from planner.scene.model import Scene
    from planner.search.corridors import Corridor
    from planner.search.grid_optimum import GridOptimum
    from planner.search.route import Route

__all__ = ["Solution", "Prepared", "free_space_for", "colony_obstacles", "prepare",
           "grid_yardstick", "run_colonies", "solve", "route_data"]


@dataclass(frozen=True)
class Prepared:
    """A scene made ready for the colony: ``scene`` (the user's, with its S, T and radius),
    ``free_space`` (built on its configuration scene, ``free_space.scene``) and ``route``
    (Dijkstra from S to T; the corridor and global optima follow when first read)."""

    scene: Scene
    free_space: FreeSpace = field(repr=False)
    route: Route = field(repr=False)

    @property
    def obstacles(self) -> tuple[Any, ...]:
        """The obstacles the colony avoids: the configuration scene's (grown by the radius)."""
        return tuple(self.free_space.scene.obstacles)


@dataclass(frozen=True)
class Solution:
    """What :func:`solve` made: the prepared scene and the ``antlink solve --json`` object
    (``data``: plain lists and floats, keys documented in docs/api.md)."""

    prepared: Prepared = field(repr=False)
    data: dict[str, Any] = field(repr=False)

    @property
    def reachable(self) -> bool:
        """True when T can be reached from S."""
        return bool(self.data["reachable"])


def free_space_for(scene: Scene, base: FreeSpace | None = None) -> FreeSpace:
    """The MAKLINK free space of ``scene`` for its robot radius: built on
    :func:`planner.scene.cspace.configuration_scene` (the scene itself for radius 0).

    ``base``: the free space of the scene this one was edited from (reused where the edit
    cannot have changed it, see ``planner.freespace.linkmemo``).

    Raises:
        SceneError: S or T too close to an obstacle for the radius, or a degenerate scene.
    """
    from planner.freespace.build import build_free_space
    from planner.scene.cspace import configuration_scene

    return build_free_space(configuration_scene(scene), base=base)


def colony_obstacles(scene: Scene) -> tuple[Any, ...]:
    """The obstacles the colony avoids on ``scene``: its configuration scene's (grown by the
    robot radius; the scene's own for radius 0), those :attr:`Prepared.obstacles` holds, without
    building the free space.

    Raises:
        SceneError: S or T too close to an obstacle for the radius.
    """
    from planner.scene.cspace import configuration_scene

    return tuple(configuration_scene(scene).obstacles)


def prepare(scene: Scene, free_space: FreeSpace | None = None) -> Prepared:
    """Free space (unless given: it must be ``free_space_for(scene)`` or one with the same
    obstacles) and the route from ``scene.start`` to ``scene.target``.

    Raises:
        SceneError: S or T inside an obstacle, outside the field or too close for the radius.
    """
    from planner.search.route import plan_route

    fs = free_space if free_space is not None else free_space_for(scene)
    return Prepared(scene, fs, plan_route(fs, scene.start, scene.target))


def grid_yardstick(route: Route, grid: GridValue | np.ndarray) -> GridOptimum:
    """The shortest path whose points all lie on the colony's lambda grid (the best any
    colony on this grid can find; the colony never sees it). ``grid``: a grid value of the
    colony parameters (``11``, ``"paper"``) or the lambdas themselves (``(G,)`` or one row
    per link). Computed and kept by the route (:meth:`~planner.search.route.Route.grid_optimum`).

    Raises:
        ValueError: for an unreachable route or a malformed grid.
    """
    import numpy as np

    from planner.colony.graph import grid_lambdas

    lam = grid if isinstance(grid, np.ndarray) else grid_lambdas(grid)
    return route.grid_optimum(lam)


def run_colonies(start: Sequence[float], target: Sequence[float],
                 corridors: Sequence[Corridor | np.ndarray], obstacles: Sequence[Any],
                 params: ColonyParams) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The colony search on the given corridors to the end (one corridor: the paper's
    single colony, bit for bit): the ``"aco"`` object of ``antlink solve --json`` and one
    row per corridor (see :func:`planner.colony.corridor_search.run_corridors`).

    ``corridors``: :class:`~planner.search.corridors.Corridor` candidates, or plain portal
    arrays ``(n, 2, 2)`` (a sweep worker gets them as data from its parent).
    """
    import numpy as np

    from planner.colony.corridor_search import run_corridors
    from planner.search.corridors import Corridor

    cands = [c if isinstance(c, Corridor) else
             Corridor(rank, (), np.asarray(c, dtype=float).reshape(-1, 2, 2), float("nan"))
             for rank, c in enumerate(corridors)]
    return run_corridors(start, target, cands, obstacles, params)


def route_data(prepared: Prepared) -> dict[str, Any]:
    """The ``antlink solve --json`` object without the colony and the grid optimum."""
    scene, fs, route = prepared.scene, prepared.free_space, prepared.route
    dj = route.dijkstra
    out: dict[str, Any] = {
        "scene": scene.name,
        "source": scene.source,
        "radius": scene.radius,
        "start": list(route.start),
        "target": list(route.target),
        "links": fs.links.tolist(),
        "automatic_links": fs.automatic,
        "cells": len(fs.cells),
        "reachable": route.reachable,
        "dijkstra": {
            "length": dj.length if route.reachable else None,
            "nodes": list(dj.names),
            "path": dj.path.tolist(),
            "links": [k + 1 for k in route.link_ids],
        },
        "optimum": None,
    }
    if route.reachable:
        corridor, glob = route.corridor, route.global_opt
        assert corridor is not None and glob is not None and corridor.lambdas is not None
        out["optimum"] = {
            "corridor_length": corridor.length,
            "corridor_path": corridor.path.tolist(),
            "corridor_lambdas": corridor.lambdas.tolist(),
            "global_length": glob.length,
            "global_path": glob.path.tolist(),
        }
    return out


def solve(scene: Scene, params: ColonyParams | None = None, *, colony: bool = True,
          free_space: FreeSpace | None = None) -> Solution:
    """Plan on ``scene`` (its S, T and radius): Dijkstra, the exact corridor and global
    optima, the grid optimum of ``params.grid``, the candidate corridors and (unless
    ``colony`` is False) the colony search on them. An unreachable T is an answer, not an
    error: ``reachable`` False, no optimum, no colony.

    Raises:
        SceneError: S or T inside an obstacle, outside the field or too close for the radius.
    """
    from planner.colony.params import ColonyParams

    params = params if params is not None else ColonyParams()
    prepared = prepare(scene, free_space)
    data = route_data(prepared)
    if prepared.route.reachable:
        _add_grid_optimum(data, prepared.route, params)
        _add_corridors(data, prepared, params, colony)
        data["gaps"] = _gaps(data)
    return Solution(prepared, data)


def _add_grid_optimum(data: dict[str, Any], route: Route, params: ColonyParams) -> None:
    """``optimum.grid_*``: the best path the colony's (first) grid holds."""
    g = grid_yardstick(route, params.grid)
    data["optimum"].update(grid=params.grid, grid_length=g.length, grid_path=g.path.tolist(),
                           grid_lambdas=g.lambdas.tolist())


def _add_corridors(data: dict[str, Any], prepared: Prepared, params: ColonyParams,
                   colony: bool) -> None:
    """``corridors`` (the K tried, planner/corridors), ``winner``, ``aco`` (the winner's
    colony; with K = 1 the paper's single colony) and ``optimum.best_corridor_length``."""
    from planner.search.corridors import candidate_corridors
    from planner.search.funnel import corridor_optimum

    fs, route = prepared.free_space, prepared.route
    cands = candidate_corridors(fs, route, params.corridors)
    if colony:
        data["aco"], rows = run_colonies(route.start, route.target, cands, prepared.obstacles,
                                         params)
    else:
        rows = [{"rank": c.rank, "links": [i + 1 for i in c.link_ids], "estimate": c.estimate,
                 "colony_length": None, "iterations": 0, "seed": None} for c in cands]
    for c, row in zip(cands, rows):  # the yardstick of each corridor, reported beside it
        opt = route.corridor if c.rank == 0 else corridor_optimum(
            route.start, route.target, c.portals, fs.local.frame)
        assert opt is not None
        row["corridor_optimum"] = opt.length
    data["corridors"] = rows
    data["winner"] = data["aco"]["corridor"] if colony else None
    data["optimum"]["best_corridor_length"] = min(r["corridor_optimum"] for r in rows)


def _gaps(data: dict[str, Any]) -> dict[str, Any]:
    from planner.search.grid_optimum import gap_decomposition

    opt = data["optimum"]
    colony = data["aco"]["length"] if "aco" in data else None
    return gap_decomposition(data["dijkstra"]["length"], opt["grid_length"],
                             opt["corridor_length"], opt["global_length"], colony,
                             opt.get("best_corridor_length"))
