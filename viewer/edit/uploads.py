"""A session's inbox of uploaded files: what viser's upload callback hands over, waiting for
the session's worker (which serves them in :mod:`viewer.edit.files`).

Kept apart from the file handlers so the Edit tab (:mod:`viewer.edit.panel`), which owns the
inbox, does not import the handlers that read it.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Any

from viewer.edit.map_files import MapParts

MAX_UPLOAD_BYTES = 2 * 1024 * 1024
"""Largest uploaded scene file (a 150-obstacle forest is about 40 KB)."""
MAX_STAGED = 4
"""Uploads waiting for the worker at most (a flood of uploads keeps only the latest)."""


class Uploads:
    """Files uploaded to a session, waiting for its worker.

    viser's callbacks :meth:`put` them (a deque append under a lock), the worker takes them.
    The upload *request* coalesces like every value request, so a map's YAML and image sent
    one after the other wait here, not in the request. At most :data:`MAX_STAGED` wait; a
    file over the byte limit is kept as its size only, for the refusal. ``parts`` (worker
    only) holds the half of a map uploaded so far.
    """

    def __init__(self, max_bytes: int = MAX_UPLOAD_BYTES) -> None:
        self.max_bytes = max_bytes
        self._lock = threading.Lock()
        self._items: deque[tuple[str, bytes | int | None, Any]] = deque(maxlen=MAX_STAGED)
        self.parts = MapParts()

    def put(self, value: Any, client: Any) -> None:
        """Keep an uploaded file (viser's ``UploadedFile``) for the worker."""
        name = str(getattr(value, "name", ""))[:120] or "upload"
        content = getattr(value, "content", None)
        if isinstance(content, (bytes, bytearray)):
            content = len(content) if len(content) > self.max_bytes else bytes(content)
        else:
            content = None
        with self._lock:
            self._items.append((name, content, client))

    def take(self) -> list[tuple[str, bytes | int | None, Any]]:
        """The waiting files, oldest first (and forget them)."""
        with self._lock:
            items = list(self._items)
            self._items.clear()
        return items
