"""A run's result as plain JSON data: a scene file with the results beside it.

The export is a valid scene file (``antlink solve export.json`` reopens it): the scene with the
run's S and T, and everything the run produced under the top-level ``"results"`` key, which the
scene loader ignores (docs/scene-format.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planner.colony.snapshot import ColonySnapshot
from planner.runs.run import RunState
from planner.scene.model import Scene

FORMAT = "antlink-result/2"


def _num(v: Any) -> float | None:
    f = float(v)
    return f if math.isfinite(f) else None


def _colony(snap: ColonySnapshot, params: Any) -> dict[str, Any]:
    out = {
        "params": params.to_dict(),
        "iteration": int(snap.iteration),
        "best_length": _num(snap.best_length),
        "best_iteration": int(snap.best_iteration),
        "best_lambdas": np.asarray(snap.best_lambdas).tolist(),
        "best_path": np.asarray(snap.best_path).tolist(),
        "history": np.asarray(snap.history).tolist(),
        "iter_best_history": np.asarray(snap.iter_best_history).tolist(),
    }
    stag = getattr(snap, "stagnation_history", None)
    if stag is not None:
        out["stagnation_history"] = np.asarray(stag).tolist()
    return out


def result_dict(scene: Scene, links: np.ndarray, state: RunState,
                start: tuple[float, float], target: tuple[float, float]) -> dict[str, Any]:
    """The scene (with this S and T) as a scene-file dict, plus ``"results"``."""
    out: dict[str, Any] = dict(scene.with_endpoints(start, target).to_dict())
    res: dict[str, Any] = {
        "format": FORMAT,
        "phase": state.phase.value,
        "links": np.asarray(links).tolist(),
        "params": state.params.to_dict(),
    }
    route = state.route
    if route is not None:
        res["dijkstra"] = {
            "reachable": bool(route.dijkstra.reachable),
            "length": _num(route.dijkstra.length),
            "nodes": list(route.dijkstra.names),
            "path": np.asarray(route.dijkstra.path).tolist(),
        }
        res["link_ids"] = [int(i) + 1 for i in route.link_ids]
        for key, opt in (("corridor_optimum", route.corridor), ("global_optimum",
                                                                route.global_opt)):
            res[key] = None if opt is None else {
                "length": _num(opt.length), "path": np.asarray(opt.path).tolist()}
    if state.snapshot is not None:
        res["colony"] = _colony(state.snapshot, state.params)
    if state.snapshot_b is not None and state.params_b is not None:
        res["colony_b"] = _colony(state.snapshot_b, state.params_b)
    search = state.corridors
    if search is not None:  # --corridors K > 1: every corridor tried and the leader
        res["corridors"] = [{
            "rank": c.rank,
            "links": [int(i) + 1 for i in c.link_ids],
            "estimate": _num(c.estimate),
            "alive": bool(alive),
            "colony_length": None if snap is None else _num(snap.best_length),
            "iterations": 0 if snap is None else int(snap.iteration),
            "best_path": None if snap is None else np.asarray(snap.best_path).tolist(),
        } for c, snap, alive in zip(search.corridors, search.snapshots, search.alive)]
        res["winner"] = int(search.leader)
    out["results"] = res
    return out
