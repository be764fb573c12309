"""Drawing a session's run: the scene frame, the walking ants, the numbers and the inspector.

Called by the session's worker only (the one writer of its handles), within the frame budget.
What changed is found by comparing the run's version numbers with what was drawn last, so a
frame sends only the layers that moved on.
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from planner.colony.colony import ColonySnapshot
from planner.runs.pipeline import grid_yardstick
from planner.runs.run import Phase, RunState
from viewer.draw.corridors import draw_corridors
from viewer.pacing import PLOT_HZ
from viewer.stats import inspector_markdown

if TYPE_CHECKING:
    from viewer.session import Session

log = logging.getLogger("antlink.viewer")


def draw_frame(s: Session) -> None:
    """Push the current state to the scene nodes (one atomic frame)."""
    state = s.state
    if state is None or state.route is None or s.queue.closed:
        return
    searching = state.phase is Phase.DIJKSTRA
    dj_key = (state.route_version, state.dijkstra_index, searching)
    corridors = state.corridors.iteration if state.corridors is not None else -1
    colony_key = (state.colony_version, state.iteration, state.snapshot_b is not None,
                  s.cursor, corridors)
    with s.atomic():
        if dj_key != s.drawn_dj:
            s.drawing.set_dijkstra(state.route, state.dijkstra, finished=not searching)
            s.drawn_dj = dj_key
        walking = draw_walk(s)
        if colony_key != s.drawn_colony and not walking:
            frame = None
            if s.cursor is not None and s.run is not None:
                frame = s.run.history.frame(s.cursor)
            if frame is not None:
                s.heat = s.drawing.set_snapshot(frame, state.route.portals)
            elif state.snapshot is not None:
                s.heat = s.drawing.set_snapshot(state.snapshot, state.route.portals,
                                            state.snapshot_b)
            else:
                s.drawing.clear_colony()
                s.heat = (math.nan, math.nan)
            draw_corridors(s.drawing, state)
            s.drawn_colony = colony_key
    s.dirty = s.walk is not None
    s.draw_count += 1


def draw_walk(s: Session) -> bool:
    """Draw the ants part-way along their tours; True while they are still walking."""
    if s.walk is None:
        return False
    start, duration, snap = s.walk
    f = (time.monotonic() - start) / max(duration, 1e-6)
    if f >= 1.0 or not s.playing or s.cursor is not None:
        s.walk = None
        s.drawing.clear_walk()
        return False
    s.drawing.set_walk(snap, f)
    s.dirty = True  # the next frame moves them on
    return True


def grid_length(s: Session, state: RunState, snap: ColonySnapshot | None) -> float:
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
        log.warning("%s: grid optimum unavailable", s.name)
        return math.nan


def reference_lengths(s: Session, state: RunState) -> tuple[float, float, float]:
    """(grid, corridor, global) optimum lengths: the grid one on colony A's grid."""
    route = state.route
    if route is None or not route.reachable:
        return (math.nan,) * 3
    corr = route.corridor.length if route.corridor is not None else math.nan
    # Hidden until revealed, and computed only then (Route computes it when first read).
    glob = route.global_opt.length if s.revealed and route.global_opt is not None else math.nan
    return (grid_length(s, state, state.snapshot), corr, glob)


def draw_stats(s: Session, now: float) -> None:
    s.stats_dirty = False
    state = s.state
    refs = reference_lengths(s, state) if state is not None else (math.nan,) * 3
    grid_b = grid_length(s, state, state.snapshot_b) if state is not None else math.nan
    replay = None
    if s.cursor is not None and s.run is not None:
        frame = s.run.history.frame(s.cursor)
        if frame is not None:
            first, last = s.run.history.span()
            replay = (frame.iteration, frame.best_length, len(s.run.history), first, last)
    s.view.show(state, playing=s.playing, rate=s.iterations_per_second(),
                   revealed=s.revealed, heat=s.heat, refs=refs, now=now,
                   plot_hz=PLOT_HZ, grid_b=grid_b, replay=replay)
    if state is not None:
        nc = max(1, state.params.iterations)
        if s.panels.timeline.max != nc:
            s.panels.timeline.max = nc
    show_inspector(s)
    if s.playing:  # the plot is rate-limited: come back for it
        s.stats_dirty = True


def show_inspector(s: Session) -> None:
    run = s.run
    name = s.inspecting
    if run is None or name is None:
        text = "Pick a link to see how the next ant chooses."
        s.drawing.set_inspected(None)
    else:
        layer = s.link_names().index(name)
        lane = s.lane if run.colony_b is not None else "A"
        text = inspector_markdown(run.inspect(layer, lane), name)
        assert run.route is not None
        s.drawing.set_inspected(run.route.portals[layer])
    if s.panels.inspector.content != text:
        s.panels.inspector.content = text
