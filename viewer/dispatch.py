"""One table: request kind -> handler, and :func:`serve`, which runs one request.

The handler families sit below this module and never import it (nor the session): the run
(:mod:`viewer.handlers`: scene, S/T, parameters, pacing, replay, view, export), the teaching
tools (:mod:`viewer.teaching`), the path downloads (:mod:`viewer.downloads`) and the edit wing
(:mod:`viewer.edit.handlers`, :mod:`viewer.edit.files`). Every handler has the signature
``handler(session, value, client)``; the kinds and the order a batch of them is served in are
:mod:`viewer.requests`'.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from planner.scene.errors import SceneError
from viewer import downloads, teaching
from viewer import handlers as run
from viewer.edit import files
from viewer.edit import handlers as edit

if TYPE_CHECKING:
    from viewer.session import Session

log = logging.getLogger("antlink.viewer")

Handler = Callable[["Session", Any, Any], None]

HANDLERS: dict[str, Handler] = {
    # the run: scene, S/T, parameters, pacing, replay, camera, export
    "scene": run.on_scene, "reset": run.on_reset, "move": run.on_move, "param": run.on_param,
    "speed": run.on_speed, "unlimited": run.on_unlimited, "animate": run.on_animate,
    "layer": run.on_layer, "place": run.on_place, "click": run.on_click, "play": run.on_play,
    "pause": run.on_pause, "step": run.on_step, "seek": run.on_seek, "view": run.on_view,
    "export": run.on_export, "path_download": downloads.on_path_download,
    # the teaching tools
    "race": teaching.on_race, "lane": teaching.on_lane, "reveal": teaching.on_reveal,
    "inspect": teaching.on_inspect, "lesson": teaching.on_lesson,
    "lesson_prev": teaching.on_lesson_prev, "lesson_next": teaching.on_lesson_next,
    # editing: clicks, drags and buttons
    "edit_mode": edit.on_edit_mode, "draw": edit.on_draw, "cancel": edit.on_cancel,
    "edit_click": edit.on_edit_click, "close": edit.on_close, "edit_drag": edit.on_edit_drag,
    "mesh_drag": edit.on_mesh_drag, "delete_at": edit.on_delete_at, "delete": edit.on_delete,
    "undo": edit.on_undo, "redo": edit.on_redo, "radius": edit.on_radius,
    # the edit wing's files
    "random": files.on_random, "save_as": files.on_save_as, "download": files.on_download,
    "upload": files.on_upload, "upload_file": files.on_upload_file,
    "restore": files.on_restore, "autosave": files.on_autosave,
}
"""Every request a session serves (``upload_file`` is served by ``upload``, once per file)."""


def serve(session: Session, kind: str, value: Any, client: Any) -> None:
    """Run the handler of one request; failures become notifications, never crashes.

    A refused value is a one-line warning; a handler failing unexpectedly is logged with its
    traceback and counted (:meth:`Session.count_error`).
    """
    handler = HANDLERS.get(kind)
    if handler is None:
        log.warning("%s: unknown request %.40r", session.name, kind)
        return
    try:
        handler(session, value, client)
    except SceneError as exc:
        log.warning("%s: refused %s: %.160s", session.name, kind, exc)
        session.notify(client, "Not possible", str(exc))
    except (ValueError, TypeError, KeyError, IndexError, OverflowError) as exc:
        # A browser sent something we refuse: one line, no traceback.
        log.warning("%s: refused %s=%.80r: %.160s", session.name, kind, value, exc)
        session.notify(client, "Refused", f"{kind}: {exc}")
    except Exception as exc:
        session.count_error()
        log.exception("%s: request %s=%.80r failed", session.name, kind, value)
        session.notify(client, "Request failed", f"{kind}: {exc}")
