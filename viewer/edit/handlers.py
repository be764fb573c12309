"""Handlers of the edit requests: clicks, drags and buttons turned into :mod:`planner.scene.edit`
edits (run by the session's worker through :func:`viewer.dispatch.serve`).

Clicks arrive as rays (``scene.on_click``): in edit mode a click selects the obstacle whose top
face or footprint the ray meets, or a corner of the selected obstacle when it lands near one;
while drawing it adds a corner where the ray meets the ground. The selected obstacle (or
corner) carries a gizmo; its drag end is the move. A refused edit is a one-line warning and a
notification, and the scene stays as it was.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.scene.edit import (
    MAX_DRAWN_VERTICES,
    add_obstacle,
    delete_obstacle,
    move_obstacle,
    move_vertex,
)
from planner.scene.errors import SceneError
from planner.scene.model import Scene
from viewer.edit.editor import PICK_UNITS, obstacle_at, obstacle_under

if TYPE_CHECKING:
    from viewer.session import Session

DOUBLE_CLICK_S = 0.45
"""Two clicks on one spot within this long close the polygon being drawn."""


def on_edit_mode(session: Session, value: Any, client: Any) -> None:
    editor = session.editor
    editor.enabled = bool(value)
    if client is None:
        session.panels.edit.mode.value = editor.enabled
    if not editor.enabled:
        editor.select(None)
    editor.sync_drags()
    editor.show("Edit mode on: click or drag an obstacle (Shift+click deletes it)."
                if editor.enabled else "")


def on_draw(session: Session, _value: Any, client: Any) -> None:
    editor = session.editor
    editor.select(None)
    editor.draft = []
    editor.view.show_draft(np.zeros((0, 2)))
    editor.show("**Drawing:** click the corners on the ground; click the first corner, "
            "double-click or *Close polygon* to finish.")
    session.notify(client, "Draw an obstacle", "Click its corners on the ground; click the first "
             "corner again or double-click to close it.", color="blue")


def on_cancel(session: Session, _value: Any, _client: Any) -> None:
    editor = session.editor
    if editor.draft is None:
        return
    editor.draft = None
    editor.view.show_draft(np.zeros((0, 2)))
    editor.show("Drawing cancelled.")


def _ray(origin: Any, direction: Any) -> tuple[np.ndarray, np.ndarray]:
    """A click's ray as the browser sent it, checked: (origin, direction)."""
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))):
        raise ValueError("click ray is not finite")
    return o, d


def on_edit_click(session: Session, value: Any, client: Any) -> None:
    editor = session.editor
    origin, direction, when = value
    o, d = _ray(origin, direction)
    when = float(when)
    if not math.isfinite(when):
        raise ValueError("click time is not finite")
    if d[2] >= -1e-12:
        raise ValueError("the click did not hit the ground (look down at the field)")
    ground = _on_plane(o, d, 0.0)
    if editor.draft is not None:
        _draw_click(session, ground, when, client)
    elif editor.enabled:
        editor.pick(_on_plane(o, d, editor.view.wall), ground)


def _draw_click(session: Session, p: np.ndarray, when: float, client: Any) -> None:
    editor = session.editor
    draft = editor.draft
    assert draft is not None
    xmin, ymin, xmax, ymax = session.scene.bounds
    if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
        editor.refuse(client, f"the click at ({p[0]:.4g}, {p[1]:.4g}) lies outside the field")
        return
    r = PICK_UNITS * editor.view.unit
    last_t, last_p = editor.last_click
    editor.last_click = (when, p)
    near_first = len(draft) >= 3 and math.dist(p, draft[0]) <= r
    double = (len(draft) >= 3 and 0 <= when - last_t <= DOUBLE_CLICK_S
              and math.dist(p, last_p) <= r)
    if near_first or double:
        on_close(session, None, client)
        return
    if draft and math.dist(p, draft[-1]) <= 1e-9 * r:
        return  # the same point twice (the second click of a double click on 2 corners)
    if len(draft) >= MAX_DRAWN_VERTICES:
        editor.refuse(client, f"an obstacle has at most {MAX_DRAWN_VERTICES} corners")
        return
    draft.append((float(p[0]), float(p[1])))
    editor.view.show_draft(np.array(draft))
    editor.show(f"**Drawing:** {len(draft)} corner{'s' if len(draft) != 1 else ''}; click the "
            "first corner, double-click or *Close polygon* to finish.")


def on_close(session: Session, _value: Any, client: Any) -> None:
    editor = session.editor
    if editor.draft is None:
        raise SceneError("nothing is being drawn: press Draw obstacle first")
    if len(editor.draft) < 3:
        raise SceneError(f"a polygon needs at least 3 corners, {len(editor.draft)} clicked so far")
    ring, editor.draft = np.array(editor.draft), None
    try:
        new = add_obstacle(editor.scene, ring)
    except SceneError as exc:
        editor.view.show_draft(ring, refused=True)
        editor.refuse(client, str(exc))
        return
    editor.view.show_draft(np.zeros((0, 2)))
    editor.commit(new, f"obstacle {_which(new, ring)} added", client)


def on_edit_drag(session: Session, value: Any, client: Any) -> None:
    editor = session.editor
    pos, phase = value
    i, j = editor.selected, editor.vertex
    if i is None or editor.anchor is None or editor.stack is None:
        return  # a drag of a gizmo whose selection has gone
    p = np.asarray(pos, dtype=np.float64).reshape(2)
    if not np.all(np.isfinite(p)):
        raise ValueError("gizmo position is not finite")
    ring = np.asarray(editor.stack.current.obstacles[i].exterior.coords[:-1], dtype=np.float64)
    if str(phase) != "end":
        xmin, ymin, xmax, ymax = session.scene.bounds  # the gizmo's limits: a browser keeps to them
        q = np.clip(p, (xmin, ymin), (xmax, ymax))
        moved = ring + (q - editor.anchor) if j is None else _with_vertex(ring, j, q)
        editor.view.show_ghost(moved)
        return
    editor.view.show_ghost(None)
    delta = p - editor.anchor
    if float(np.hypot(*delta)) <= 1e-9 * editor.view.unit:
        return
    try:
        if j is None:
            new = move_obstacle(editor.scene, i, float(delta[0]), float(delta[1]))
            what = f"obstacle {i + 1} moved by ({delta[0]:.3g}, {delta[1]:.3g})"
        else:
            new = move_vertex(editor.scene, i, j, p)
            what = f"corner {j + 1} of obstacle {i + 1} moved"
    except SceneError as exc:
        editor.view.place_gizmo(editor.anchor)  # back where it was
        editor.refuse(client, str(exc))
        return
    before = len(editor.stack.current.obstacles)
    editor.commit(new, what, client)
    if len(new.obstacles) == before:
        editor.select(i, j)  # keep working on it (unless a merge renumbered the obstacles)


def on_mesh_drag(session: Session, value: Any, client: Any) -> None:
    """An obstacle's body dragged: selected at the start, its ghost follows the pointer on the
    ground, and the release moves it (as a drag of its gizmo does). viser runs the callbacks
    on a thread pool, so an update may come after its end: updates count only between a
    start and an end, and every event carries the grab point, so the end needs no state."""
    editor = session.editor
    name, grab, end, cam, phase = value
    g = np.asarray(grab, dtype=np.float64).reshape(3)
    e = np.asarray(end, dtype=np.float64).reshape(3)
    c = None if cam is None else np.asarray(cam, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(e))
            and (c is None or np.all(np.isfinite(c)))):
        raise ValueError("drag position is not finite")
    phase, name = str(phase), str(name)
    if phase not in ("start", "update", "end"):
        raise ValueError(f"unknown drag phase {phase[:20]!r}")
    if not editor.enabled or editor.draft is not None:
        return
    meshes = session.drawing.layers.get("obstacles", [])
    i = next((k for k, h in enumerate(meshes) if h.name == name), None)
    if i is None:
        return  # a mesh an edit has replaced since
    if phase == "update" and editor.dragging != name:
        return
    editor.dragging = name if phase != "end" else None
    if editor.selected != i or editor.vertex is not None:
        editor.select(i)
    if phase == "start":
        return
    assert editor.anchor is not None
    pos = editor.anchor + (_drag_on_ground(g, e, c) - g[:2])
    on_edit_drag(session, (tuple(pos), phase), client)


def on_delete_at(session: Session, value: Any, client: Any) -> None:
    """Shift+click in edit mode: delete the obstacle under the pointer."""
    editor = session.editor
    o, d = _ray(*value)
    if not editor.enabled or editor.draft is not None or editor.stack is None or d[2] >= -1e-12:
        return
    hit = obstacle_under(editor.stack.current, _on_plane(o, d, editor.view.wall),
                         _on_plane(o, d, 0.0))
    if hit is None:
        editor.show("Shift+click on an obstacle to delete it.")
        return
    editor.select(hit)
    on_delete(session, None, client)  # as if selected and Delete pressed


def on_delete(session: Session, _value: Any, client: Any) -> None:
    editor = session.editor
    if editor.selected is None:
        raise SceneError("select an obstacle first (edit mode on, then click it)")
    i = editor.selected
    new = delete_obstacle(editor.scene, i)
    editor.commit(new, f"obstacle {i + 1} deleted", client)


def on_undo(session: Session, _value: Any, client: Any) -> None:
    editor = session.editor
    assert editor.stack is not None
    editor.adopt(editor.stack.undo(), f"undone ({editor.stack.depth} more to undo)", client)


def on_redo(session: Session, _value: Any, client: Any) -> None:
    editor = session.editor
    assert editor.stack is not None
    editor.adopt(editor.stack.redo(), "redone", client)


def on_radius(session: Session, value: Any, client: Any) -> None:
    editor = session.editor
    r = float(value)
    slider = session.panels.edit.radius
    current = float(editor.stack.current.radius) if editor.stack else 0.0
    if not (math.isfinite(r) and 0.0 <= r <= float(slider.max)):
        slider.value = current
        raise ValueError(f"robot radius must be in 0..{slider.max:g}, got {r}")
    if abs(r - current) <= 1e-12:
        return
    try:
        new = editor.scene.with_radius(r)
    except SceneError as exc:
        slider.value = current
        editor.refuse(client, str(exc))
        return
    editor.commit(new, f"robot radius {r:g}", client)


def _on_plane(o: np.ndarray, d: np.ndarray, z: float) -> np.ndarray:
    t = (z - o[2]) / d[2]
    return (o + t * d)[:2]


def _drag_on_ground(grab: np.ndarray, end: np.ndarray, cam: np.ndarray | None) -> np.ndarray:
    """Where the pointer is over the ground plane of the grab point: viser reports it on a
    plane facing the camera through the grab point, so follow the camera's ray through it
    down (or up) to the grab point's height; straight from above the two planes agree."""
    if cam is not None:
        d = end - cam
        # (not along the ground, and towards it: a ray the plane lies ahead of)
        if abs(d[2]) > 1e-9 * (np.hypot(d[0], d[1]) + abs(d[2])) and (grab[2] - cam[2]) / d[2] > 0:
            return _on_plane(cam, d, grab[2])
    return end[:2].copy()


def _with_vertex(ring: np.ndarray, j: int, p: np.ndarray) -> np.ndarray:
    out = ring.copy()
    out[j] = p
    return out


def _which(scene: Scene, ring: np.ndarray) -> int:
    """1-based number of the obstacle that now covers the drawn ring's first corner."""
    hit = obstacle_at(scene, ring[0])
    return (hit if hit is not None else len(scene.obstacles) - 1) + 1
