"""Editing a scene: add, move and delete obstacles, move one vertex; undo and redo.

Every edit takes a :class:`~planner.scene.model.Scene` and returns a new one (scenes are immutable),
validated exactly like a scene file: the edited scene goes through
:func:`planner.scene.validate.scene_from_dict`, so an edit is refused for the same reasons a file is
(a self-intersecting polygon, a vertex outside the bounds, S or T covered, a single-point touch)
and with the same one-line :class:`~planner.scene.errors.SceneError`, worded for the obstacle the
user touched ("the new obstacle", "the moved obstacle"). An obstacle that comes to overlap
others is merged with them into one polygon (shapely ``union``): that is what drawing over an
obstacle means. A merge that would enclose free space (a ring of obstacles) is refused: the
scene format has no holes.

Explicit ``links`` of a hand-drawn scene no longer fit once an obstacle changes, so an edited
scene builds its links automatically (``links`` becomes ``None``).

Obstacle and vertex indices are 0-based here (Python); messages count from 1, as the loader's do.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import shapely
from shapely.geometry import Polygon

from planner.scene.errors import SceneError
from planner.scene.model import Scene
from planner.scene.validate import scene_from_dict

__all__ = ["add_obstacle", "move_obstacle", "delete_obstacle", "move_vertex", "EditStack",
           "MAX_DRAWN_VERTICES"]

MAX_DRAWN_VERTICES = 200
"""Most vertices of an obstacle drawn or merged in an edit (a scene file allows 10 000)."""

_SOURCE = "edit"


def add_obstacle(scene: Scene, vertices: Sequence[Sequence[float]] | np.ndarray) -> Scene:
    """``scene`` with a new polygon obstacle (merged with any obstacle it overlaps).

    Raises:
        SceneError: fewer than 3 vertices, non-finite numbers, a polygon that is not simple,
            outside the bounds, covering S or T, or any other reason a scene file is refused.
    """
    ring = _ring("the new obstacle", vertices)
    return _with(scene, list(scene.obstacles), ring, len(scene.obstacles), "the new obstacle")


def move_obstacle(scene: Scene, i: int, dx: float, dy: float) -> Scene:
    """``scene`` with obstacle ``i`` translated by ``(dx, dy)`` (merged where it overlaps)."""
    i = _index(scene, i)
    d = _finite_pair("the move", (dx, dy))
    ring = np.asarray(scene.obstacles[i].exterior.coords[:-1], dtype=np.float64) + d
    rest = [o for k, o in enumerate(scene.obstacles) if k != i]
    return _with(scene, rest, ring, i, "the moved obstacle")


def delete_obstacle(scene: Scene, i: int) -> Scene:
    """``scene`` without obstacle ``i``."""
    i = _index(scene, i)
    obstacles = [o for k, o in enumerate(scene.obstacles) if k != i]
    return _validated(scene, obstacles, None, "")


def move_vertex(scene: Scene, i: int, j: int, xy: Sequence[float] | np.ndarray) -> Scene:
    """``scene`` with vertex ``j`` of obstacle ``i`` at ``xy`` (merged where it now overlaps)."""
    i = _index(scene, i)
    coords = np.asarray(scene.obstacles[i].exterior.coords[:-1], dtype=np.float64)
    if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < len(coords):
        raise SceneError(f"obstacle {i + 1} has no vertex {_shown(j, 1)} "
                         f"(it has {len(coords)})")
    coords[int(j)] = _finite_pair(f"vertex {int(j) + 1}", xy)
    rest = [o for k, o in enumerate(scene.obstacles) if k != i]
    return _with(scene, rest, coords, i, "the edited obstacle")


class EditStack:
    """Undo/redo over immutable scenes: the scene before every edit is kept.

    ``current`` is the scene now; :meth:`apply` records a new one (and drops what could be
    redone), :meth:`undo` / :meth:`redo` walk back and forth. At most ``limit`` edits are kept
    (the oldest go first), so memory is bounded: a scene is a few KB to a few hundred KB.
    """

    def __init__(self, base: Scene, limit: int = 100) -> None:
        if limit < 1:
            raise ValueError(f"limit must be at least 1, got {limit}")
        self.limit = int(limit)
        self._scenes: list[Scene] = [base]
        self._at = 0

    @property
    def current(self) -> Scene:
        return self._scenes[self._at]

    @property
    def can_undo(self) -> bool:
        return self._at > 0

    @property
    def can_redo(self) -> bool:
        return self._at < len(self._scenes) - 1

    @property
    def depth(self) -> int:
        """Edits that can be undone."""
        return self._at

    def apply(self, scene: Scene) -> Scene:
        """Make ``scene`` current (an edit of the current one); returns it."""
        del self._scenes[self._at + 1:]
        self._scenes.append(scene)
        if len(self._scenes) > self.limit + 1:
            del self._scenes[0]
        self._at = len(self._scenes) - 1
        return scene

    def undo(self) -> Scene:
        """Back to the scene before the last edit.

        Raises:
            IndexError: nothing to undo.
        """
        if not self.can_undo:
            raise IndexError("nothing to undo")
        self._at -= 1
        return self.current

    def redo(self) -> Scene:
        """Forward to the scene of the edit undone last.

        Raises:
            IndexError: nothing to redo.
        """
        if not self.can_redo:
            raise IndexError("nothing to redo")
        self._at += 1
        return self.current


# ---------------------------------------------------------------------- helpers
def _index(scene: Scene, i: int) -> int:
    n = len(scene.obstacles)
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n:
        raise SceneError(f"no obstacle {_shown(i, 1)} (the scene has {n})")
    return int(i)


def _shown(v: object, offset: int) -> str:
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v) + offset)
    return repr(v)[:20]


def _finite_pair(what: str, xy: Sequence[float] | np.ndarray) -> np.ndarray:
    try:
        p = np.asarray(xy, dtype=np.float64).reshape(2)
    except (TypeError, ValueError):
        raise SceneError(f"{what} must be two numbers, got {str(xy)[:40]}") from None
    if not np.all(np.isfinite(p)):
        raise SceneError(f"{what} holds a non-finite number")
    return p


def _ring(what: str, vertices: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    try:
        ring = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise SceneError(f"{what} must be a list of [x, y] vertices") from None
    if ring.ndim != 2 or ring.shape[1] != 2:
        raise SceneError(f"{what} must be a list of [x, y] vertices")
    if len(ring) > 3 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]  # a closed ring: the repeated first vertex is not a vertex
    if len(ring) < 3:
        raise SceneError(f"{what} needs at least 3 vertices, got {len(ring)}")
    if len(ring) > MAX_DRAWN_VERTICES:
        raise SceneError(f"{what} has {len(ring)} vertices, more than the limit of "
                         f"{MAX_DRAWN_VERTICES} for an edit")
    if not np.all(np.isfinite(ring)):
        raise SceneError(f"{what} holds a non-finite number")
    return ring


def _with(scene: Scene, others: list[Polygon], ring: np.ndarray, at: int, what: str) -> Scene:
    """``others`` plus the polygon ``ring`` at position ``at``, merged with what it overlaps,
    validated as a scene file; messages name the polygon as ``what``."""
    poly = Polygon(ring)
    merged: list[int] = []
    if poly.is_valid and others:
        geoms = np.array(others, dtype=object)
        tree = shapely.STRtree(geoms)
        hits = tree.query(poly, predicate="intersects")
        over = shapely.relate_pattern(geoms[hits], poly, "T********") if len(hits) else []
        merged = sorted(int(k) for k, o in zip(hits, over) if o)
    if merged:
        ring = _merge(poly, [others[k] for k in merged], what)
        at = min([at, *merged])
        others = [o for k, o in enumerate(others) if k not in set(merged)]
        at = min(at, len(others))
    obstacles: list[Polygon | np.ndarray] = list(others)
    obstacles.insert(at, ring)
    label = what if not merged else f"{what} (merged with {len(merged)} it overlaps)"
    return _validated(scene, obstacles, at, label)


def _merge(poly: Polygon, others: list[Polygon], what: str) -> np.ndarray:
    """The exterior of the union of ``poly`` and the obstacles it overlaps."""
    union = shapely.union_all([poly, *others])
    if union.geom_type != "Polygon":  # cannot happen for overlapping parts; guard anyway
        raise SceneError(f"{what} and the obstacles it overlaps do not merge into one polygon")
    if len(union.interiors):
        raise SceneError(f"{what} would enclose free space with the obstacles it overlaps "
                         f"(a hole; obstacles cannot have holes)")
    # Union leaves collinear vertices where edges met; drop them (exactly straight only).
    union = shapely.simplify(union, 0.0)
    ring = np.asarray(union.exterior.coords[:-1], dtype=np.float64)
    if len(ring) > MAX_DRAWN_VERTICES:
        raise SceneError(f"{what} merged with the obstacles it overlaps has {len(ring)} "
                         f"vertices, more than the limit of {MAX_DRAWN_VERTICES} for an edit")
    return ring


def _validated(scene: Scene, obstacles: list, at: int | None, what: str) -> Scene:
    """Build the edited scene through the loader; reword its messages for the edit."""
    data = scene.to_dict()
    data.pop("links", None)
    data["obstacles"] = [np.asarray(o.exterior.coords[:-1] if isinstance(o, Polygon) else o,
                                    dtype=np.float64).tolist() for o in obstacles]
    try:
        edited = scene_from_dict(data, source=_SOURCE)
    except SceneError as exc:
        raise SceneError(_reword(str(exc), at, what)) from None
    return replace(edited, source=scene.source)


def _reword(msg: str, at: int | None, what: str) -> str:
    """``edit: obstacle 9, vertex 2 ...`` -> ``the new obstacle, vertex 2 ...``."""
    msg = msg.removeprefix(f"{_SOURCE}: ")
    if at is not None and what:
        n = at + 1
        msg = re.sub(rf"\bobstacles {n} and (\d+)\b", rf"{what} and obstacle \1", msg)
        msg = re.sub(rf"\bobstacles (\d+) and {n}\b", rf"obstacle \1 and {what}", msg)
        msg = re.sub(rf"\bobstacle {n}\b", what, msg)
    return msg

