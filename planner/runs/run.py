"""One planning run, stepped: Dijkstra node by node, then colony iterations, then done.

This is the state machine behind the viewer's Play/Step/Reset and S/T moves, kept free of any
front end so the CLI, tests and benchmarks can drive it (as OMPL keeps a planner apart from
whoever watches it). A :class:`Run` owns a route (S, T on a free space), the recorded Dijkstra
search and a colony; :meth:`Run.advance` makes one unit of progress and :attr:`Run.state` is an
immutable :class:`RunState` a view can draw.

Phases::

    DIJKSTRA --(last step)--> COLONY --(Nc iterations)--> DONE
       any --(S/T with no path)--> NOPATH

With ``animate`` off a run starts (and restarts) in COLONY. :attr:`Run.history` keeps slim
frames of colony A's iterations (bounded, see :mod:`planner.runs.history`) for a replay. An
optional second colony B (``params_b``) steps in lockstep with A on the same route: the race
of two parameter sets.

With ``params.corridors`` K > 1, lane A is a
:class:`~planner.colony.corridor_search.CorridorSearch`: K corridors, one colony each, under one
budget (:attr:`RunState.corridors`). Colony A (the snapshot, the history, the inspector) stays the
one on the Dijkstra corridor, the paper's; once it is eliminated its last snapshot stays while the
others go on. Colony B of a race always runs on the Dijkstra corridor.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.colony.colony import Colony
from planner.colony.corridor_search import CorridorSearch, CorridorSnapshot
from planner.colony.params import ColonyParams
from planner.colony.snapshot import ColonySnapshot
from planner.freespace.build import FreeSpace
from planner.freespace.graph import MidpointGraph
from planner.runs.history import History
from planner.scene.errors import SceneError
from planner.search.corridors import candidate_corridors
from planner.search.dijkstra import settle
from planner.search.route import Route, plan_route

__all__ = ["Phase", "DijkstraTrace", "DijkstraView", "Inspection", "RunState", "Run",
           "MAX_TRACE_CELLS"]

MAX_TRACE_CELLS = 2_000_000
"""Largest steps x nodes table recorded for the Dijkstra animation (16 MB of distances); a
bigger search is not animated (the run goes straight to the colony)."""


class Phase(enum.Enum):
    """Where a run is."""

    DIJKSTRA = "dijkstra"
    COLONY = "colony"
    DONE = "done"
    NOPATH = "nopath"


@dataclass(frozen=True)
class DijkstraView:
    """Dijkstra's state after ``index`` nodes moved from N (tentative) to M (settled).

    ``order`` is M in settling order, ``dist`` the tentative distance of every node (inf where
    none yet), ``pred`` its predecessor (-1 where none), ``settled`` the node just moved.
    """

    index: int
    settled: int
    order: np.ndarray
    dist: np.ndarray
    pred: np.ndarray


@dataclass(frozen=True)
class DijkstraTrace:
    """A whole Dijkstra search, recorded compactly: ``(k,)`` settling order and ``(k, N)``
    tentative distances and predecessors after each of the k steps."""

    order: np.ndarray
    dist: np.ndarray
    pred: np.ndarray

    @classmethod
    def record(cls, graph: MidpointGraph, keep_all: bool = True) -> DijkstraTrace:
        """Run Dijkstra on ``graph``; with ``keep_all`` False (or a table above
        :data:`MAX_TRACE_CELLS`) only the final step is kept."""
        n = len(graph.names)
        keep_all = keep_all and n * n <= MAX_TRACE_CELLS
        order: list[int] = []
        dists: list[np.ndarray] = []
        preds: list[np.ndarray] = []
        last = None
        # The live lists of the search (dijkstra_steps' tuple copies per step cost O(n^2):
        # ~6 ms on forest, where only the last step is kept).
        for u, _, dist, pred in settle(graph):
            order.append(int(u))
            last = (dist, pred)
            if keep_all:
                dists.append(np.asarray(dist, dtype=np.float64))
                preds.append(np.asarray(pred, dtype=np.int32))
        if not keep_all and last is not None:
            dists = [np.asarray(last[0], dtype=np.float64)]
            preds = [np.asarray(last[1], dtype=np.int32)]
        arrays = (np.asarray(order, dtype=np.int32),
                  np.asarray(dists, dtype=np.float64).reshape(-1, n),
                  np.asarray(preds, dtype=np.int32).reshape(-1, n))
        for a in arrays:
            a.setflags(write=False)
        return cls(*arrays)

    @property
    def steps(self) -> int:
        """Number of settling steps of the search."""
        return len(self.order)

    @property
    def animated(self) -> bool:
        """True when every step is recorded (not only the last)."""
        return len(self.dist) == len(self.order)

    def view(self, index: int) -> DijkstraView | None:
        """The state after ``index`` steps (1..steps); None for 0 or an empty search."""
        if index <= 0 or not len(self.order):
            return None
        index = min(index, self.steps)
        row = index - 1 if self.animated else len(self.dist) - 1
        return DijkstraView(index, int(self.order[index - 1]), self.order[:index],
                            self.dist[row], self.pred[row])


@dataclass(frozen=True)
class RunState:
    """What a view needs to draw a run at one moment (immutable).

    ``route_version`` changes whenever the route (S, T, scene) changes, ``colony_version``
    whenever a colony (re)starts: views compare them to know what to redraw.
    """

    phase: Phase
    route: Route | None
    dijkstra: DijkstraView | None
    dijkstra_index: int
    dijkstra_steps: int
    snapshot: ColonySnapshot | None
    snapshot_b: ColonySnapshot | None
    params: ColonyParams
    params_b: ColonyParams | None
    route_version: int
    colony_version: int
    corridors: CorridorSnapshot | None = None
    """The corridor search (K > 1 corridors), None with the paper's single corridor."""

    @property
    def iteration(self) -> int:
        """Colony iterations done (0 before the colony's first)."""
        return self.snapshot.iteration if self.snapshot is not None else 0

    @property
    def searching(self) -> bool:
        """True while the Dijkstra animation is under way."""
        return self.phase is Phase.DIJKSTRA


@dataclass(frozen=True)
class Inspection:
    """Why the next ant picks each candidate point of link ``layer`` (formulas 4/10).

    The ant stands on ``point`` of the previous layer (the best-so-far path's point there; S
    for the first link); ``lambdas`` are the candidates' positions on the link, ``terms`` the
    colony's :meth:`~planner.colony.colony.Colony.transition_terms` (tau^alpha, eta^beta,
    gamma^epsilon, probability, q0).
    """

    layer: int
    point: int
    lambdas: np.ndarray
    terms: dict[str, object]


@dataclass
class Run:
    """A route on a free space, its Dijkstra search and its colony (or two, for a race).

    Args:
        free_space: the scene's MAKLINK model.
        start, target: S and T.
        params: colony A's parameters; ``params_b``: colony B's (None: no race).
        animate: record and step through the Dijkstra search before the colony.

    Raises:
        SceneError: if S or T lies inside an obstacle or outside the field.
    """

    free_space: FreeSpace
    start: tuple[float, float]
    target: tuple[float, float]
    params: ColonyParams = field(default_factory=ColonyParams)
    animate: bool = True
    params_b: ColonyParams | None = None

    def __post_init__(self) -> None:
        self.start = _point(self.start, "start S")
        self.target = _point(self.target, "target T")
        self.route: Route | None = None
        self.trace: DijkstraTrace | None = None
        self.colony: Colony | None = None
        self.colony_b: Colony | None = None
        self.search: CorridorSearch | None = None
        self.corridor_snapshot: CorridorSnapshot | None = None
        self.snapshot: ColonySnapshot | None = None
        self.snapshot_b: ColonySnapshot | None = None
        self.phase = Phase.DIJKSTRA
        self.dijkstra_index = 0
        self.route_version = 0
        self.colony_version = 0
        self.iterations_done = 0
        self.history = History()
        self.plan()

    # ------------------------------------------------------------------ state
    @property
    def state(self) -> RunState:
        """The run now, as an immutable value."""
        trace = self.trace
        steps = trace.steps if trace is not None else 0
        index = self.dijkstra_index if self.phase is Phase.DIJKSTRA else steps
        return RunState(
            phase=self.phase, route=self.route,
            dijkstra=trace.view(index) if trace is not None else None,
            dijkstra_index=index, dijkstra_steps=steps,
            snapshot=self.snapshot, snapshot_b=self.snapshot_b,
            params=self.params, params_b=self.params_b,
            route_version=self.route_version, colony_version=self.colony_version,
            corridors=self.corridor_snapshot)

    @property
    def iteration(self) -> int:
        """Colony A's iterations done."""
        return self.snapshot.iteration if self.snapshot is not None else 0

    @property
    def finished(self) -> bool:
        """True when advancing does nothing more (done, or no path)."""
        return self.phase in (Phase.DONE, Phase.NOPATH)

    # ------------------------------------------------------------------ transitions
    def plan(self, animate: bool | None = None) -> RunState:
        """Plan S -> T again and start over: Dijkstra (animated or not), then a fresh colony.

        Raises:
            SceneError: for an S or T in an obstacle or outside the field (nothing changes).
        """
        animate = self.animate if animate is None else animate
        route = plan_route(self.free_space, self.start, self.target)
        self.route = route
        self.trace = DijkstraTrace.record(route.graph, keep_all=animate)
        self.route_version += 1
        self._drop_colonies()
        if not route.reachable:
            self.phase = Phase.NOPATH
        elif animate and self.trace.animated and self.trace.steps:
            self.phase = Phase.DIJKSTRA
            self.dijkstra_index = 0
        else:
            self._start_colonies()
        return self.state

    def move(self, key: str, xy: Sequence[float]) -> RunState:
        """Move S (``key`` "S") or T ("T") and plan again.

        Raises:
            SceneError: for a non-finite position, or one in an obstacle or outside the field;
                the run keeps its last valid S, T and route.
        """
        if key not in ("S", "T"):
            raise SceneError(f"unknown end point {key!r} (expected S or T)")
        p = _point(xy, "start S" if key == "S" else "target T")
        old = (self.start, self.target)
        if key == "S":
            self.start = p
        else:
            self.target = p
        try:
            return self.plan()
        except SceneError:
            self.start, self.target = old
            raise

    def advance(self) -> RunState:
        """One unit of progress: a Dijkstra step, or one iteration of each colony."""
        if self.phase is Phase.DIJKSTRA:
            self.dijkstra_index += 1
            if self.trace is None or self.dijkstra_index >= self.trace.steps:
                self._start_colonies()
        elif self.phase is Phase.COLONY and self.colony is not None:
            if self.search is not None:
                self.corridor_snapshot = self.search.step()
                snap = self.corridor_snapshot.snapshots[0]
                if snap is not None and snap is not self.snapshot:  # still stepping
                    self.snapshot = snap
                    self.history.record(snap)
                done_a = self.corridor_snapshot.done
            else:
                self.snapshot = self.colony.step()
                self.history.record(self.snapshot)
                done_a = self.snapshot.done
            if self.colony_b is not None:
                self.snapshot_b = self.colony_b.step()
            self.iterations_done += 1
            if done_a and (self.snapshot_b is None or self.snapshot_b.done):
                self.phase = Phase.DONE
        return self.state

    def skip_dijkstra(self) -> RunState:
        """End the Dijkstra animation now and start the colony."""
        if self.phase is Phase.DIJKSTRA:
            self._start_colonies()
        return self.state

    def restart_colony(self) -> RunState:
        """A fresh colony on the same route (Play after the end)."""
        if self.route is not None and self.route.reachable:
            self._start_colonies()
        return self.state

    def set_params(self, lane: str = "A", **changes: object) -> bool:
        """Change colony ``lane``'s parameters ("A", or "B" in a race); True if it restarted.

        Structural changes restart that colony; the others apply from its next iteration.

        Raises:
            ValueError: for an unknown name or an out-of-range value (nothing changes).
        """
        if lane == "B":
            if self.params_b is None:
                raise ValueError("no race: colony B does not exist")
            self.params_b = self.params_b.replace(**changes)
            colony, which = self.colony_b, "b"
        else:
            old = self.params
            self.params = self.params.replace(**changes)
            colony, which = self.colony, "a"
        if colony is None:
            return False
        if which == "a" and (self.search is not None or self.params.corridors > 1):
            # one budget over K colonies: a structural change (K itself too) starts a new
            # search, in a race both lanes afresh (they stay in lockstep)
            if self.search is None or old.changed_structural(self.params):
                self._start_colonies()
                return True
            self.search.set_params(**changes)
            return False
        restarted = colony.set_params(**changes)
        if restarted:
            self._restart_lane(which)
        return restarted

    def set_race(self, params_b: ColonyParams | None) -> RunState:
        """Start (``params_b`` given) or end (None) a race; the colonies start afresh."""
        self.params_b = params_b
        if self.phase in (Phase.COLONY, Phase.DONE):
            self._start_colonies()
        return self.state

    def inspect(self, layer: int, lane: str = "A") -> Inspection | None:
        """The transition terms of link ``layer`` for colony ``lane`` (None before it runs).

        Raises:
            ValueError: for a layer outside the route's links.
        """
        colony = self.colony_b if lane == "B" else self.colony
        snap = self.snapshot_b if lane == "B" else self.snapshot
        if colony is None or snap is None:
            return None
        grid = np.asarray(snap.grid_values)
        if not 0 <= layer < len(grid):
            raise ValueError(f"link {layer}: the route crosses {len(grid)} link(s)")
        point = 0
        if layer > 0:
            best = float(np.asarray(snap.best_lambdas)[layer - 1])
            point = int(np.argmin(np.abs(grid[layer - 1] - best)))
        return Inspection(layer, point, grid[layer].copy(), colony.transition_terms(layer, point))

    # ------------------------------------------------------------------ internals
    def _drop_colonies(self) -> None:
        self.colony = self.colony_b = None
        self.search = None
        self.corridor_snapshot = None
        self.snapshot = self.snapshot_b = None
        self.history.clear()
        self.colony_version += 1

    def _new_colony(self, params: ColonyParams) -> Colony:
        route = self.route
        assert route is not None
        return Colony(route.start, route.target, route.portals,
                      self.free_space.scene.obstacles, params)

    def _start_colonies(self) -> None:
        self._drop_colonies()
        route = self.route
        if self.params.corridors > 1 and route is not None:
            cands = candidate_corridors(self.free_space, route, self.params.corridors)
            self.search = CorridorSearch(route.start, route.target, cands,
                                         self.free_space.scene.obstacles, self.params)
            self.colony = self.search.colonies[0]
        else:
            self.colony = self._new_colony(self.params)
        if self.params_b is not None:
            self.colony_b = self._new_colony(self.params_b)
        self.phase = Phase.COLONY

    def _restart_lane(self, which: str) -> None:
        # In a race a restart of one colony restarts both: they must stay in lockstep.
        if self.colony_b is not None:
            self._start_colonies()
            return
        self.snapshot = None
        self.history.clear()
        self.colony_version += 1
        if self.phase is Phase.DONE:
            self.phase = Phase.COLONY


def _point(xy: Sequence[float], what: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in list(xy)[:2])
    except (TypeError, ValueError):
        raise SceneError(f"{what}: expected two numbers, got {xy!r:.60}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise SceneError(f"{what}: ({x}, {y}) is not a finite point")
    return (x, y)
