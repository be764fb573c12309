"""Handlers of the teaching tools: reveal, race, lesson, replay and the probability inspector.

Like :mod:`viewer.handlers` (whose ``serve`` dispatches here too): run by the session's worker,
checking what the browser sent, changing the run or the session, never drawing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from planner.runs.lessons import load_lesson
from viewer import handlers as h
from viewer.draw.layers import DEFAULT_HIDDEN

if TYPE_CHECKING:
    from viewer.session import Session


def on_race(s: Session, value: Any, client: Any) -> None:
    """Start a race (A classic, B improved, both from the current parameters) or end it."""
    run = s.run
    assert run is not None
    on = bool(value)
    if on == (run.params_b is not None):
        return
    if on:
        run.params = run.params.replace(variant="classic")
        run.set_race(run.params.replace(variant="improved"))
    else:
        run.set_race(None)
        s.lane = "A"
    if client is None:
        s.panels.race.value = on
    s.panels.lane.visible = on
    s.panels.lane.value = s.lane
    s.panels.show_params(run.params if s.lane == "A" else run.params_b)
    s.mark_dirty()


def on_lane(s: Session, value: Any, client: Any) -> None:
    """Which colony the parameter controls edit in a race."""
    lane = str(value)
    if lane not in ("A", "B"):
        raise ValueError(f"unknown colony {lane[:10]!r}")
    run = s.run
    assert run is not None
    s.lane = lane if run.params_b is not None else "A"
    if client is None:
        s.panels.lane.value = s.lane
    s.panels.show_params(run.params_b if s.lane == "B" else run.params)


def on_reveal(s: Session, value: Any, client: Any) -> None:
    """Show (or hide again) the exact optima: ghosts, plot lines, table rows."""
    s.revealed = bool(value)
    if client is None:
        s.panels.reveal.value = s.revealed
    s.drawing.set_revealed(s.revealed)
    s.mark_dirty(stats_only=True)


def on_lesson(s: Session, value: Any, client: Any) -> None:
    """Start a lesson (its scene and parameters, then its first figure), or end it."""
    name = str(value)
    if name == "off":  # leaving a lesson: the layers as a fresh session has them
        s.lesson = None
        s.panels.caption.content = ""
        for key in s.drawing.visible:
            h.on_layer(s, (key, key not in DEFAULT_HIDDEN), None)
        if client is None:
            s.panels.lesson.value = "off"
        return
    lesson = load_lesson(name)
    if client is None:
        s.panels.lesson.value = name
    h.on_scene(s, lesson.scene, None)
    for key, v in lesson.params.items():
        h.on_param(s, (key, v), None)
    s.lesson = (lesson, 0)
    _lesson_step(s)


def on_lesson_prev(s: Session, _value: Any, _client: Any) -> None:
    _lesson_move(s, -1)


def on_lesson_next(s: Session, _value: Any, _client: Any) -> None:
    _lesson_move(s, +1)


def _lesson_move(s: Session, delta: int) -> None:
    if s.lesson is None:
        on_lesson(s, "paper", None)
        return
    lesson, k = s.lesson
    s.lesson = (lesson, min(max(k + delta, 0), len(lesson.steps) - 1))
    _lesson_step(s)


def _lesson_step(s: Session) -> None:
    """Apply one figure: its layers, its run (still, the search, or the colony), its caption."""
    assert s.lesson is not None
    lesson, k = s.lesson
    step = lesson.steps[k]
    for key in s.drawing.visible:
        h.on_layer(s, (key, key in step.layers), None)
    on_reveal(s, False, None)
    h.on_pause(s, None, None)
    h.on_speed(s, step.speed, None)
    h.on_unlimited(s, False, None)
    animate = step.run != "colony"
    h.on_animate(s, animate, None)
    h.on_reset(s, None, None)
    if step.run != "still":
        h.on_play(s, None, None)
    s.panels.caption.content = (f"**{step.title}** ({k + 1} of {len(lesson.steps)})\n\n"
                                f"{step.caption}")


def on_seek(s: Session, value: Any, client: Any) -> None:
    """Show a past iteration of this run (0: back to live). Pauses; Play resumes live."""
    k = int(round(float(value)))
    run = s.run
    assert run is not None
    if k <= 0 or run.snapshot is None or k >= run.iteration:
        s.cursor = None
    else:
        s.playing = False
        s.cursor = k
    if client is None or (s.cursor is None and k != 0):
        s.panels.timeline.value = 0 if s.cursor is None else k
    s.mark_dirty()


def on_inspect(s: Session, value: Any, client: Any) -> None:
    """Choose the link of the probability inspector ("off" or a V name of the route)."""
    name = str(value)
    names = s.link_names()
    if name != "off" and name not in names:
        raise ValueError(f"{name[:20]!r} is not a link of the route")
    s.inspecting = None if name == "off" else name
    if client is None:
        s.panels.inspect.value = name
    s.mark_dirty(stats_only=True)


TEACHING = {
    "race": on_race, "lane": on_lane, "reveal": on_reveal, "inspect": on_inspect,
    "seek": on_seek, "lesson": on_lesson, "lesson_prev": on_lesson_prev,
    "lesson_next": on_lesson_next,
}
