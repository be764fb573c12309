"""The run's requests: one ``on_<kind>`` per kind (scene, S/T, parameters, pacing, replay,
layers, camera, export), run by the session's worker; the family the teaching tools and the
edit wing build on.

A handler converts what the browser sent (never trusted: every value is checked against the
viewer's ranges), changes the :class:`planner.runs.run.Run` or the session's
:class:`~viewer.state.ViewState` (and its pacer), and marks what must be redrawn. Handlers do
not draw the run themselves; the renderer does, within the frame budget.
:func:`viewer.dispatch.serve` finds the handler of a request and turns a refused value into a
one-line warning and a notification for the browser that sent it. Only ``TYPE_CHECKING``
imports of the session: a handler gets it as its first argument.
"""

from __future__ import annotations

import json
import logging
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.colony.params import PARAMS_BY_NAME, validate_viewer_value
from planner.formats.userscenes import PREFIX as USER_PREFIX
from planner.runs.problem import problem_for, scene_names
from planner.runs.run import Phase
from planner.scene.errors import SceneError
from planner.search.visibility import visibility_graph
from viewer.draw.camera import set_view
from viewer.panels import control_value

if TYPE_CHECKING:
    from viewer.session import Session

log = logging.getLogger("antlink.viewer")

SNAP_BACK_S = 0.6
"""An invalid S/T position without a drag end is reverted after this long."""


def advance(session: Session) -> None:
    """One unit of progress of the run; pauses at the end."""
    run = session.run
    if run is None:
        return
    before = run.phase
    session.view_state.cursor = None
    run.advance()
    if before is Phase.COLONY:
        session.rate.stepped()
    if run.finished:
        session.view_state.playing = False
    session.mark_dirty()


def on_scene(session: Session, name: Any, client: Any) -> None:
    name = str(name)
    user = session.store is not None and name.startswith(USER_PREFIX)
    if not user and name not in scene_names():
        raise SceneError(f"unknown scene {name[:60]!r}")
    if name == session.entry:
        return
    session.view_state.playing = False
    try:
        if user:  # the user's saved, uploaded or autosaved scene, with its own S and T
            if session.store is None:
                raise SceneError(f"{name[:60]!r}: this server keeps no user scenes")
            scene = session.store.load(name)
            session.load(problem_for(scene), start=scene.start, target=scene.target, entry=name)
        else:
            session.load(problem_for(name))
    except SceneError:
        session.panels.scene.value = session.entry
        raise
    if client is not None:
        on_view(session, "3D", None)


def on_reset(session: Session, _value: Any, _client: Any) -> None:
    session.view_state.playing = False
    assert session.run is not None
    session.run.animate = session.view_state.animate
    session.run.plan()
    session.after_plan()


def on_move(session: Session, value: Any, client: Any) -> None:
    """Move S or T: from a gizmo drag (``final`` at its end; ``dragged`` set, so the gizmo
    is not written back) or the number fields: ``(key, position, final[, dragged])``."""
    key, pos, final, *rest = value
    if len(rest) > 1:
        raise ValueError("a move is (end point, position, final[, dragged])")
    dragged = bool(rest) and rest[0] is True
    key = str(key)
    if key not in ("S", "T"):
        raise ValueError(f"unknown end point {key[:10]!r}")
    run = session.run
    assert run is not None
    run.animate = session.view_state.animate
    try:
        run.move(key, pos)
    except SceneError as exc:
        # Keep the last valid route; revert the gizmo now (drag end) or soon.
        session.drawing.mark_endpoint(key, False)
        if final:
            refuse_endpoint(session, key, client, str(exc))
        else:
            session.view_state.snap_backs[key] = (_now() + SNAP_BACK_S, client)
        return
    session.view_state.snap_backs.pop(key, None)
    was_playing = session.view_state.playing
    session.after_plan(dragged=key if dragged else None)
    if run.phase is Phase.NOPATH:
        session.notify(client, "No path", "T cannot be reached from S from here.")
    elif final and session.view_state.animate and was_playing:
        session.view_state.playing = True  # the new search plays from its first step


def refuse_endpoint(session: Session, key: str, client: Any, why: str = "") -> None:
    """Tell the browser why, and put the gizmo back at the last valid place."""
    session.view_state.snap_backs.pop(key, None)
    name = "start S" if key == "S" else "target T"
    session.notify(client, f"Invalid {name}",
             (why or f"{name} must lie in free space inside the field") + "; moved back.")
    run = session.run
    assert run is not None
    session.drawing.set_endpoint(key, run.start if key == "S" else run.target, valid=True)
    session.panels.show_endpoints(run.start, run.target)


def on_param(session: Session, value: Any, client: Any) -> None:
    name, raw = value
    param = PARAMS_BY_NAME.get(str(name))
    if param is None:
        raise ValueError(f"unknown parameter {str(name)[:40]!r}")
    run = session.run
    assert run is not None
    lane = session.view_state.lane if run.params_b is not None else "A"
    current = run.params_b if lane == "B" and run.params_b is not None else run.params
    try:
        # The one check of a control's value: its type, then the viewer's range, in words
        # that name the parameter. (Run.set_params keeps the declaration's own guard.)
        v = validate_viewer_value(param, control_value(param, raw))
    except (ValueError, TypeError, OverflowError) as exc:
        log.warning("%s: refused parameter %s=%.80r: %.160s", session.name, param.name, raw,
                    exc)
        session.panels.show_params(current)  # put the control back
        session.notify(client, "Invalid parameter", str(exc)[:300])
        return
    if getattr(current, param.name) == v:
        return
    run.set_params(lane, **{param.name: v})
    if client is None:  # not from the control itself (scripts, tests): show it there
        session.panels.show_params(run.params_b if lane == "B" else run.params)
    session.mark_dirty()


def on_speed(session: Session, value: Any, client: Any) -> None:
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"speed must be a positive number, got {v}")
    slider = session.panels.speed
    session.view_state.speed = min(max(v, float(slider.min)), float(slider.max))
    # Write the control only for a clamped value or a request from elsewhere: writing it on
    # every drag event would race the browser's newer values (viser keeps one value).
    if client is None or session.view_state.speed != v:
        slider.value = int(round(session.view_state.speed))
    session.pacer.now()


def on_unlimited(session: Session, value: Any, client: Any) -> None:
    session.view_state.unlimited = bool(value)
    if client is None:
        session.panels.unlimited.value = session.view_state.unlimited
    session.pacer.now()


def on_animate(session: Session, value: Any, client: Any) -> None:
    session.view_state.animate = bool(value)
    if client is None:
        session.panels.animate.value = session.view_state.animate
    run = session.run
    assert run is not None
    run.animate = session.view_state.animate
    if not session.view_state.animate and run.phase is Phase.DIJKSTRA:
        run.skip_dijkstra()
        session.mark_dirty()


def on_layer(session: Session, value: Any, client: Any) -> None:
    key, visible = value
    if key not in session.drawing.visible:
        raise ValueError(f"unknown layer {str(key)[:40]!r}")
    if key == "visibility" and visible:
        show_visibility(session)
    session.drawing.set_layer(key, bool(visible))
    if client is None:
        session.panels.layers[key].value = bool(visible)


def on_place(session: Session, value: Any, client: Any) -> None:
    """Arm click-to-place: the next click on the ground moves S or T there."""
    key = str(value)
    if key not in ("S", "T"):
        raise ValueError(f"unknown end point {key[:10]!r}")
    session.view_state.placing = key
    session.notify(client, f"Place {key}", f"Click the field where {key} should go.", color="blue")


def on_click(session: Session, value: Any, client: Any) -> None:
    """A click in the scene: where its ray meets the ground, if click-to-place is armed."""
    if session.view_state.placing is None:
        return
    origin, direction = (np.asarray(v, dtype=np.float64).reshape(3) for v in value)
    if not (np.all(np.isfinite(origin)) and np.all(np.isfinite(direction))):
        raise ValueError("click ray is not finite")
    if direction[2] >= -1e-12:
        raise ValueError("the click did not hit the ground (look down at the field)")
    t = -origin[2] / direction[2]
    x, y = (origin + t * direction)[:2]
    key, session.view_state.placing = session.view_state.placing, None
    on_move(session, (key, (float(x), float(y)), True), client)


def on_play(session: Session, _value: Any, _client: Any) -> None:
    run = session.run
    assert run is not None
    if run.phase is Phase.NOPATH:
        return
    if session.view_state.cursor is not None:  # leave the replay: back to the live run
        session.view_state.cursor = None
        session.panels.timeline.value = 0
    elif run.phase is Phase.DONE:
        run.restart_colony()  # play again from a fresh colony
    session.view_state.playing = True
    session.pacer.now()
    session.mark_dirty()


def on_pause(session: Session, _value: Any, _client: Any) -> None:
    session.view_state.playing = False
    session.view_state.walk = None
    session.mark_dirty()


def on_step(session: Session, _value: Any, _client: Any) -> None:
    session.view_state.playing = False
    if session.view_state.cursor is not None:  # in a replay, Step moves on one iteration of it
        on_seek(session, session.view_state.cursor + 1, None)
        return
    run = session.run
    if run is not None and not run.finished:
        advance(session)


def on_seek(session: Session, value: Any, client: Any) -> None:
    """Show a past iteration of this run (0: back to live). Pauses; Play resumes live."""
    k = int(round(float(value)))
    run = session.run
    assert run is not None
    if k <= 0 or run.snapshot is None or k >= run.iteration:
        session.view_state.cursor = None
    else:
        session.view_state.playing = False
        session.view_state.cursor = k
    if client is None or (session.view_state.cursor is None and k != 0):
        session.panels.timeline.value = 0 if session.view_state.cursor is None else k
    session.mark_dirty()


def on_view(session: Session, value: Any, client: Any) -> None:
    mode = str(value)
    if mode not in ("3D", "2D"):
        raise ValueError(f"unknown view {mode[:10]!r}")
    targets = [client] if client is not None else session.clients()
    for browser in targets:
        set_view(browser, session.scene.bounds, mode, session.view_state.camera_nudge)
    session.view_state.camera_nudge += 1


def on_export(session: Session, _value: Any, client: Any) -> None:
    data = json.dumps(session.export(), indent=1).encode()
    targets = [client] if client is not None else session.clients()
    for browser in targets:
        browser.send_file_download(f"antlink-{session.scene.name}.json", data,
                                   save_immediately=True)


def show_visibility(session: Session) -> None:
    """Draw the scene's visibility graph (built once per scene, shared by sessions)."""
    try:
        vg = visibility_graph(session.scene)
        c = np.asarray(vg.corners, dtype=np.float64).reshape(-1, 2)
        e = np.asarray(vg.edges, dtype=np.int64).reshape(-1, 2)
        edges = c[e] if len(e) else np.zeros((0, 2, 2))
    except Exception:
        log.exception("visibility graph failed")
        edges = np.zeros((0, 2, 2))
    session.drawing.set_visibility_edges(edges)


def _now() -> float:
    import time

    return time.monotonic()

