"""Requests from the browser, recorded by callbacks and served by a session's worker.

viser runs plain callbacks on a 32-thread pool, concurrently and out of order (a slider drag
fires dozens). So a callback only records a request here (a dict write under a lock) and wakes
the worker. Value requests coalesce (the latest slider value wins); list kinds keep every item
(each parameter, layer, move is its own); Play and Pause cancel each other (the later wins).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

Record = Callable[[str, Any, Any], None]
"""What a control's callback is given: ``record(kind, value, client)`` records a request for the
worker, unless it is the echo of the session's own write (viser runs a handle's callbacks when
Python assigns its value)."""
Press = Callable[[str, Any], None]
"""What a key's callback is given: ``press(kind, client)`` records its button's request unless
one already waits (a held key's repeats merge: :meth:`RequestQueue.put` ``once``)."""

LIST_KINDS = frozenset({"param", "layer", "view", "export", "step", "move", "click",
                        "lesson_prev", "lesson_next", "edit_click", "edit_drag", "mesh_drag",
                        "delete_at", "undo", "redo", "download", "path_download"})
"""Kinds whose requests accumulate instead of the latest one winning."""

ORDER = ("lesson", "lesson_prev", "lesson_next", "scene", "restore", "upload", "random",
         "edit_mode", "draw", "cancel", "edit_click", "close", "edit_drag", "mesh_drag",
         "delete_at", "delete", "undo",
         "redo", "radius", "save_as", "download", "autosave", "reset", "race", "lane", "place",
         "click", "move", "param", "speed", "unlimited", "animate", "layer", "reveal", "inspect",
         "pause", "play", "step", "seek", "view", "export", "path_download")
"""The order a batch is served in: a scene change invalidates moves; parameters before a step;
edits in the order a user makes them (draw, its clicks, close; a drag before a delete)."""


class RequestQueue:
    """Pending requests of one session, and the condition its worker sleeps on."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self._pending: dict[str, Any] = {}
        self.closed = False

    def put(self, kind: str, value: Any = None, client: Any = None, once: bool = False) -> None:
        """Record a request and wake the worker; never blocks for long.

        ``once``: not if a request of this kind already waits. A held key repeats ~30 times a
        second, faster than an undo is served; its presses would pile up and go on undoing
        after the key is let go, then be refused one by one. With ``once`` a held key acts at
        the pace the worker serves it and stops with the key.
        """
        with self.cond:
            if self.closed or (once and kind in self._pending):
                return
            if kind in LIST_KINDS:
                self._pending.setdefault(kind, []).append((value, client))
            else:
                if kind in ("play", "pause"):  # the later of Play and Pause wins
                    self._pending.pop("pause" if kind == "play" else "play", None)
                self._pending[kind] = (value, client)
            self.cond.notify_all()

    def has_pending(self) -> bool:
        """True while requests wait (call with or without the condition held)."""
        return bool(self._pending)

    def take(self) -> list[tuple[str, Any, Any]]:
        """Remove every pending request, in serving order: ``(kind, value, client)``.

        Moves keep only the latest position of each end point (a drag end arrives last and
        carries the final position, so the latest also keeps the end flag). Call with
        ``cond`` held.
        """
        pending, self._pending = self._pending, {}
        out: list[tuple[str, Any, Any]] = []
        for kind in ORDER:
            if kind not in pending:
                continue
            items = pending[kind] if kind in LIST_KINDS else [pending[kind]]
            if kind == "move":
                items = latest_moves(items)
            out.extend((kind, v, c) for v, c in items)
        return out

    def close(self) -> None:
        """Refuse further requests and wake the worker so it can stop."""
        with self.cond:
            self.closed = True
            self._pending = {}
            self.cond.notify_all()


def latest_moves(items: list[tuple[Any, Any]]) -> list[tuple[Any, Any]]:
    """Coalesce S/T moves: only one position of each end point is planned.

    viser runs a drag's callbacks on a thread pool, so its updates may be recorded after its
    end: a drag end (``final``, read once every update was applied) wins over the updates
    around it; without one the latest update wins.
    """
    latest: dict[str, tuple[Any, Any]] = {}
    ended: set[str] = set()
    for value, client in items:
        try:
            key = str(value[0])
            final = bool(value[2])
        except (TypeError, IndexError, KeyError):
            key, final = "?", False
        if final:
            ended.add(key)
        elif key in ended:
            continue  # an update of a drag whose end is already here
        latest[key] = (value, client)
    return list(latest.values())
