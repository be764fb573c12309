"""Exceptions shared by the planner's modules (and the map size limit they name), in a
module that imports nothing heavy.

The command line catches :class:`SceneError` before it has loaded numpy or shapely, so the
class lives here rather than in :mod:`planner.scene.model` (which re-exports it).
"""

from __future__ import annotations

__all__ = ["SceneError", "MapTooBig", "MissingEndpoints", "MAX_MAP_CELLS"]

MAX_MAP_CELLS = 4_000_000
"""Largest map read or written by default (2000 x 2000 cells; checked from the image header
before decoding); ``--max-cells`` raises it. Here, beside :class:`MapTooBig`, so the command
line can name it without importing numpy."""


class SceneError(ValueError):
    """An invalid scene or an invalid start/target: the message is one line for the user."""


class MapTooBig(SceneError):
    """A map image of more cells than the reader was allowed (``--max-cells``)."""

    def __init__(self, message: str, size: tuple[int, int], limit: int) -> None:
        super().__init__(message)
        self.size = size
        self.limit = limit


class MissingEndpoints(SceneError):
    """A ROS map with no start or no target, in its YAML or given. Raised once its cells are
    read and its keys checked, before any outline is built, so a front end that places S and
    T itself (the viewer) starts from ``grid`` instead of reading the map again."""

    def __init__(self, message: str, missing: tuple[str, ...], data: dict, grid: object
                 ) -> None:
        super().__init__(message)
        self.missing = missing
        self.data = data
        """the map's checked keys in the JSON form (bounds; start, target, radius if given)"""
        self.grid = grid
        """the :class:`planner.formats.rosmap.MapGrid` read"""
