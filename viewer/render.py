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


def draw_frame(session: Session) -> None:
    """Push the current state to the scene nodes (one atomic frame)."""
    state = session.state
    if state is None or state.route is None or session.queue.closed:
        return
    searching = state.phase is Phase.DIJKSTRA
    dj_key = (state.route_version, state.dijkstra_index, searching)
    corridors = state.corridors.iteration if state.corridors is not None else -1
    colony_key = (state.colony_version, state.iteration, state.snapshot_b is not None,
                  session.view_state.cursor, corridors)
    with session.atomic():
        if dj_key != session.drawn_dj:
            session.drawing.set_dijkstra(state.route, state.dijkstra, finished=not searching)
            session.drawn_dj = dj_key
        walking = draw_walk(session)
        if colony_key != session.drawn_colony and not walking:
            frame = None
            if session.view_state.cursor is not None and session.run is not None:
                frame = session.run.history.frame(session.view_state.cursor)
            if frame is not None:
                session.heat = session.drawing.set_snapshot(frame, state.route.portals)
            elif state.snapshot is not None:
                session.heat = session.drawing.set_snapshot(state.snapshot, state.route.portals,
                                            state.snapshot_b)
            else:
                session.drawing.clear_colony()
                session.heat = (math.nan, math.nan)
            draw_corridors(session.drawing, state)
            session.drawn_colony = colony_key
    session.dirty = session.view_state.walk is not None
    session.draw_count += 1


def draw_walk(session: Session) -> bool:
    """Draw the ants part-way along their tours; True while they are still walking."""
    if session.view_state.walk is None:
        return False
    start, duration, snap = session.view_state.walk
    f = (time.monotonic() - start) / max(duration, 1e-6)
    if f >= 1.0 or not session.view_state.playing or session.view_state.cursor is not None:
        session.view_state.walk = None
        session.drawing.clear_walk()
        return False
    session.drawing.set_walk(snap, f)
    session.dirty = True  # the next frame moves them on
    return True


def grid_length(s: Session, state: RunState, snap: ColonySnapshot | None) -> float:
    """The grid optimum of this route on ``snap``'s grid (cached; NaN before a colony)."""
    route = state.route
    if route is None or not route.reachable or snap is None:
        return math.nan
    if not len(route.portals):
        return float(route.dijkstra.length)
    grid = np.asarray(snap.grid_values)
    key = (state.route_version, grid.shape, hash(grid.tobytes()))
    hit = s.grid_cache.get(key)
    if hit is None:
        try:
            hit = float(grid_yardstick(route, grid).length)  # the CLI's and sweep's yardstick
        except ValueError:
            log.warning("%s: grid optimum unavailable", s.name)
            hit = math.nan
        if len(s.grid_cache) > 8:
            s.grid_cache.clear()
        s.grid_cache[key] = hit
    return hit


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


def draw_stats(session: Session, now: float) -> None:
    session.stats_dirty = False
    state = session.state
    refs = reference_lengths(session, state) if state is not None else (math.nan,) * 3
    grid_b = grid_length(session, state, state.snapshot_b) if state is not None else math.nan
    replay = None
    if session.view_state.cursor is not None and session.run is not None:
        frame = session.run.history.frame(session.view_state.cursor)
        if frame is not None:
            first, last = session.run.history.span()
            replay = (frame.iteration, frame.best_length, len(session.run.history), first, last)
    view = session.view_state
    session.view.show(state, playing=view.playing, rate=session.iterations_per_second(),
                      revealed=view.revealed, heat=session.heat, refs=refs, now=now,
                      plot_hz=PLOT_HZ, grid_b=grid_b, replay=replay)
    if state is not None:
        nc = max(1, state.params.iterations)
        if session.panels.timeline.max != nc:
            session.panels.timeline.max = nc
    show_inspector(session)
    if session.view_state.playing:  # the plot is rate-limited: come back for it
        session.stats_dirty = True


def show_inspector(session: Session) -> None:
    run = session.run
    name = session.view_state.inspecting
    if run is None or name is None:
        text = "Pick a link to see how the next ant chooses."
        session.drawing.set_inspected(None)
    else:
        layer = session.link_names().index(name)
        lane = session.view_state.lane if run.colony_b is not None else "A"
        text = inspector_markdown(run.inspect(layer, lane), name)
        assert run.route is not None
        session.drawing.set_inspected(run.route.portals[layer])
    if session.panels.inspector.content != text:
        session.panels.inspector.content = text
