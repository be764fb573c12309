"""Drawing a session's run: the scene frame, the walking ants, the numbers and the inspector.

A :class:`Renderer` per session, called by its worker only (the one writer of its handles),
within the frame budget. It keeps its own bookkeeping: what must be redrawn, when it last drew,
the change keys of what it drew last (the run's version numbers: a frame sends only the layers
that moved on), the pheromone scale shown, and how many frames it drew.
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.colony.snapshot import ColonySnapshot
from planner.runs.pipeline import grid_yardstick
from planner.runs.run import Phase, RunState
from viewer.pacing import PLOT_HZ
from viewer.stats import StatsView, inspector_markdown

if TYPE_CHECKING:
    from viewer.session import Session

log = logging.getLogger("antlink.viewer")


class Renderer:
    """Draws one session's run (scene nodes, stats, inspector) and remembers what it drew.

    Args:
        session: whose run, view state, drawing and panels.
        stats: the view of the numbers (status line, tables, colour bar, plot).
    """

    def __init__(self, session: Session, stats: StatsView) -> None:
        self.session = session
        self.stats = stats
        self.dirty = True  # the scene nodes must be redrawn
        self.stats_dirty = True  # the numbers must be re-sent
        self.last_draw = self.last_stats = 0.0
        self.drawn_dj: tuple[Any, ...] = ()  # change key of the Dijkstra layers drawn
        self.drawn_colony: tuple[Any, ...] = ()  # change key of the colony layers drawn
        self.heat = (math.nan, math.nan)  # the pheromone range the colour bar shows
        self.draw_count = 0

    @property
    def idle(self) -> bool:
        """True when nothing waits to be drawn."""
        return not (self.dirty or self.stats_dirty)

    def mark_dirty(self, stats_only: bool = False) -> None:
        """Something changed: redraw (only the numbers if ``stats_only``)."""
        if not stats_only:
            self.dirty = True
        self.stats_dirty = True

    def forget(self) -> None:
        """A new route: forget what was drawn and sent, so everything is drawn again."""
        self.drawn_dj = self.drawn_colony = ()
        self.stats.reset()

    def waits(self, now: float, draw_hz: float, stats_hz: float) -> list[float]:
        """Seconds until each pending redraw is due at these rates."""
        waits: list[float] = []
        if self.dirty:
            waits.append(self.last_draw + 1.0 / draw_hz - now)
        if self.stats_dirty:
            waits.append(self.last_stats + 1.0 / stats_hz - now)
        return waits

    def tick(self, draw_hz: float, stats_hz: float) -> None:
        """Draw what is pending and due at these rates."""
        now = time.monotonic()
        if self.dirty and now - self.last_draw >= 1.0 / draw_hz:
            self.draw_frame()
            self.last_draw = now
        if self.stats_dirty and now - self.last_stats >= 1.0 / stats_hz:
            self.draw_stats(now)
            self.last_stats = now

    def draw_frame(self) -> None:
        """Push the current state to the scene nodes (one atomic frame)."""
        session = self.session
        view = session.view_state
        state = session.state
        if state is None or state.route is None or session.queue.closed:
            return
        searching = state.phase is Phase.DIJKSTRA
        dj_key = (state.route_version, state.dijkstra_index, searching)
        corridors = state.corridors.iteration if state.corridors is not None else -1
        colony_key = (state.colony_version, state.iteration, state.snapshot_b is not None,
                      view.cursor, corridors)
        drawing = session.drawing
        with session.atomic():
            if dj_key != self.drawn_dj:
                drawing.set_dijkstra(state.route, state.dijkstra, finished=not searching)
                self.drawn_dj = dj_key
            walking = self.draw_walk()
            if colony_key != self.drawn_colony and not walking:
                frame = None
                if view.cursor is not None and session.run is not None:
                    frame = session.run.history.frame(view.cursor)
                if frame is not None:
                    self.heat = drawing.set_snapshot(frame, state.route.portals)
                elif state.snapshot is not None:
                    self.heat = drawing.set_snapshot(state.snapshot, state.route.portals,
                                                     state.snapshot_b)
                else:
                    drawing.clear_colony()
                    self.heat = (math.nan, math.nan)
                drawing.set_corridors(state)
                self.drawn_colony = colony_key
        self.dirty = view.walk is not None
        self.draw_count += 1

    def draw_walk(self) -> bool:
        """Draw the ants part-way along their tours; True while they are still walking."""
        view = self.session.view_state
        if view.walk is None:
            return False
        start, duration, snap = view.walk
        f = (time.monotonic() - start) / max(duration, 1e-6)
        if f >= 1.0 or not view.playing or view.cursor is not None:
            view.walk = None
            self.session.drawing.clear_walk()
            return False
        self.session.drawing.set_walk(snap, f)
        self.dirty = True  # the next frame moves them on
        return True

    def draw_stats(self, now: float) -> None:
        """The status line, tables, colour bar and plot; the replay slider's range."""
        session = self.session
        view = session.view_state
        self.stats_dirty = False
        state = session.state
        refs = reference_lengths(session, state) if state is not None else (math.nan,) * 3
        grid_b = grid_length(session, state, state.snapshot_b) if state is not None else math.nan
        replay = None
        run = session.run
        if view.cursor is not None and run is not None:
            frame = run.history.frame(view.cursor)
            if frame is not None:
                first, last = run.history.span()
                replay = (frame.iteration, frame.best_length, len(run.history), first, last)
        self.stats.show(state, playing=view.playing, rate=session.rate.per_second(),
                        revealed=view.revealed, heat=self.heat, refs=refs, now=now,
                        plot_hz=PLOT_HZ, grid_b=grid_b, replay=replay)
        if state is not None:
            nc = max(1, state.params.iterations)
            if session.panels.timeline.max != nc:
                session.panels.timeline.max = nc
        self.show_inspector()
        if view.playing:  # the plot is rate-limited: come back for it
            self.stats_dirty = True

    def show_inspector(self) -> None:
        """The probability inspector's table and the highlighted link."""
        session = self.session
        view = session.view_state
        run = session.run
        name = view.inspecting
        if run is None or name is None:
            text = "Pick a link to see how the next ant chooses."
            session.drawing.set_inspected(None)
        else:
            layer = session.link_names().index(name)
            lane = view.lane if run.colony_b is not None else "A"
            text = inspector_markdown(run.inspect(layer, lane), name)
            assert run.route is not None
            session.drawing.set_inspected(run.route.portals[layer])
        if session.panels.inspector.content != text:
            session.panels.inspector.content = text


def grid_length(session: Session, state: RunState, snap: ColonySnapshot | None) -> float:
    """The grid optimum of this route on ``snap``'s grid (kept by the route; NaN before a
    colony)."""
    route = state.route
    if route is None or not route.reachable or snap is None:
        return math.nan
    if not len(route.portals):
        return float(route.dijkstra.length)
    try:  # the CLI's and sweep's yardstick
        return float(grid_yardstick(route, np.asarray(snap.grid_values)).length)
    except ValueError:
        log.warning("%s: grid optimum unavailable", session.name)
        return math.nan


def reference_lengths(session: Session, state: RunState) -> tuple[float, float, float]:
    """(grid, corridor, global) optimum lengths: the grid one on colony A's grid."""
    route = state.route
    if route is None or not route.reachable:
        return (math.nan,) * 3
    corr = route.corridor.length if route.corridor is not None else math.nan
    # Hidden until revealed, and computed only then (Route computes it when first read).
    revealed = session.view_state.revealed
    glob = route.global_opt.length if revealed and route.global_opt is not None else math.nan
    return (grid_length(session, state, state.snapshot), corr, glob)
