"""The scene wing's leaf: the exceptions every reader raises, the input limits every reader
checks, and the number formatting their one-line messages use.

It imports nothing from the package and nothing heavy: the command line catches
:class:`SceneError` (and names ``MAX_MAP_CELLS`` in its help) before it has loaded numpy or
shapely (tests/test_startup.py).
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["SceneError", "MapTooBig", "MissingEndpoints", "MAX_MAP_CELLS", "MAX_FILE_BYTES",
           "MAX_DEPTH", "MAX_VALUES", "MAX_OBSTACLES", "MAX_VERTICES", "MAX_TOTAL_VERTICES",
           "MAX_LINKS", "MAX_NAME", "MAX_DESCRIPTION", "MAX_COORD", "MIN_SIZE", "MAX_OFFSET",
           "fmt_num", "fmt_point", "fmt_list"]

MAX_MAP_CELLS = 4_000_000
"""Largest map read or written by default (2000 x 2000 cells; checked from the image header
before decoding); ``--max-cells`` raises it. Here, beside :class:`MapTooBig`, so the command
line can name it without importing numpy."""

# Limits (docs/scene-format.md, "Limits"). Each one is far above what a drawn scene needs and
# low enough that loading stays within seconds and a few hundred MB.
MAX_FILE_BYTES = 16 * 1024 * 1024
"""Largest scene file read (a 10 000-obstacle forest is about 1.5 MB)."""
MAX_DEPTH = 32
"""Deepest JSON nesting (a scene needs 4 levels; ``results`` may use the rest)."""
MAX_VALUES = 1_000_000
"""Most JSON values in a file (a 10 000-obstacle forest holds about 200 000)."""
MAX_OBSTACLES = 10_000
MAX_VERTICES = 10_000
"""Vertices of one obstacle."""
MAX_TOTAL_VERTICES = 100_000
"""Vertices of all obstacles together."""
MAX_LINKS = 1_000
"""Explicit links (hand-drawn scenes; automatic links have no such limit)."""
MAX_NAME = 200
MAX_DESCRIPTION = 10_000

MAX_COORD = 1e100
"""Largest accepted |coordinate|."""
MIN_SIZE = 1e-100
"""Smallest accepted width and height of the field."""
MAX_OFFSET = 1e9
"""A field may lie at most this many times its size (longest side) from the origin."""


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


def fmt_num(v: float) -> str:
    """Short (``%g``) where that is exact, else every digit (so 1e15 + 200 is not 1e+15)."""
    short = f"{v:g}"
    return short if float(short) == v else repr(float(v))


def fmt_point(p: Iterable[float]) -> str:
    """A point (or any numbers, a numpy row too) as ``(x, y)`` in :func:`fmt_num`'s digits."""
    return "(" + ", ".join(map(fmt_num, p)) + ")"


def fmt_list(values: Iterable[float]) -> str:
    """Numbers (bounds) as ``[a, b, ...]`` in :func:`fmt_num`'s digits."""
    return "[" + ", ".join(map(fmt_num, values)) + "]"
