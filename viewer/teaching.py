"""Handlers of the teaching tools: reveal, race, lesson and the probability inspector.

Like :mod:`viewer.handlers` (whose run handlers these build on): run by the session's worker
through :mod:`viewer.dispatch`, checking what the browser sent, changing the run or the
session's view state, never drawing. The replay's ``on_seek`` is a run handler (Step walks the
replay on).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from planner.runs.lessons import load_lesson
from viewer import handlers
from viewer.draw.layers import DEFAULT_HIDDEN

if TYPE_CHECKING:
    from viewer.session import Session


def on_race(session: Session, value: Any, client: Any) -> None:
    """Start a race (A classic, B improved, both from the current parameters) or end it."""
    run = session.run
    assert run is not None
    on = bool(value)
    if on == (run.params_b is not None):
        return
    if on:
        run.params = run.params.replace(variant="classic")
        run.set_race(run.params.replace(variant="improved"))
    else:
        run.set_race(None)
        session.view_state.lane = "A"
    if client is None:
        session.panels.race.value = on
    session.panels.lane.visible = on
    session.panels.lane.value = session.view_state.lane
    session.panels.show_params(run.params if session.view_state.lane == "A" else run.params_b)
    session.mark_dirty()


def on_lane(session: Session, value: Any, client: Any) -> None:
    """Which colony the parameter controls edit in a race."""
    lane = str(value)
    if lane not in ("A", "B"):
        raise ValueError(f"unknown colony {lane[:10]!r}")
    run = session.run
    assert run is not None
    session.view_state.lane = lane if run.params_b is not None else "A"
    if client is None:
        session.panels.lane.value = session.view_state.lane
    session.panels.show_params(run.params_b if session.view_state.lane == "B" else run.params)


def on_reveal(session: Session, value: Any, client: Any) -> None:
    """Show (or hide again) the exact optima: ghosts, plot lines, table rows."""
    session.view_state.revealed = bool(value)
    if client is None:
        session.panels.reveal.value = session.view_state.revealed
    session.drawing.set_revealed(session.view_state.revealed)
    session.mark_dirty(stats_only=True)


def on_lesson(session: Session, value: Any, client: Any) -> None:
    """Start a lesson (its scene and parameters, then its first figure), or end it."""
    name = str(value)
    if name == "off":  # leaving a lesson: the layers as a fresh session has them
        session.view_state.lesson = None
        session.panels.caption.content = ""
        for key in session.drawing.visible:
            handlers.on_layer(session, (key, key not in DEFAULT_HIDDEN), None)
        if client is None:
            session.panels.lesson.value = "off"
        return
    lesson = load_lesson(name)
    if client is None:
        session.panels.lesson.value = name
    handlers.on_scene(session, lesson.scene, None)
    for key, v in lesson.params.items():
        handlers.on_param(session, (key, v), None)
    session.view_state.lesson = (lesson, 0)
    _lesson_step(session)


def on_lesson_prev(session: Session, _value: Any, _client: Any) -> None:
    _lesson_move(session, -1)


def on_lesson_next(session: Session, _value: Any, _client: Any) -> None:
    _lesson_move(session, +1)


def _lesson_move(session: Session, delta: int) -> None:
    if session.view_state.lesson is None:
        on_lesson(session, "paper", None)
        return
    lesson, k = session.view_state.lesson
    session.view_state.lesson = (lesson, min(max(k + delta, 0), len(lesson.steps) - 1))
    _lesson_step(session)


def _lesson_step(session: Session) -> None:
    """Apply one figure: its layers, its run (still, the search, or the colony), its caption."""
    assert session.view_state.lesson is not None
    lesson, k = session.view_state.lesson
    step = lesson.steps[k]
    for key in session.drawing.visible:
        handlers.on_layer(session, (key, key in step.layers), None)
    on_reveal(session, False, None)
    handlers.on_pause(session, None, None)
    handlers.on_speed(session, step.speed, None)
    handlers.on_unlimited(session, False, None)
    animate = step.run != "colony"
    handlers.on_animate(session, animate, None)
    handlers.on_reset(session, None, None)
    if step.run != "still":
        handlers.on_play(session, None, None)
    session.panels.caption.content = (f"**{step.title}** ({k + 1} of {len(lesson.steps)})\n\n"
                                f"{step.caption}")


def on_inspect(session: Session, value: Any, client: Any) -> None:
    """Choose the link of the probability inspector ("off" or a V name of the route)."""
    name = str(value)
    names = session.link_names()
    if name != "off" and name not in names:
        raise ValueError(f"{name[:20]!r} is not a link of the route")
    session.view_state.inspecting = None if name == "off" else name
    if client is None:
        session.panels.inspect.value = name
    session.mark_dirty(stats_only=True)

