"""Exceptions shared by the planner's modules, in a module that imports nothing heavy.

The command line catches :class:`SceneError` before it has loaded numpy or shapely, so the
class lives here rather than in :mod:`planner.scene` (which re-exports it).
"""

from __future__ import annotations

__all__ = ["SceneError", "MapTooBig"]


class SceneError(ValueError):
    """An invalid scene or an invalid start/target: the message is one line for the user."""


class MapTooBig(SceneError):
    """A map image of more cells than the reader was allowed (``--max-cells``)."""

    def __init__(self, message: str, size: tuple[int, int], limit: int) -> None:
        super().__init__(message)
        self.size = size
        self.limit = limit
