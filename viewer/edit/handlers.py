"""Handlers of the edit requests: clicks, drags and buttons turned into :mod:`planner.scene.edit`
edits (run by the session's worker through :func:`viewer.handlers.serve`).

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
from viewer.edit import files as edit_files
from viewer.edit.editor import PICK_UNITS, _obstacle_at, obstacle_under

if TYPE_CHECKING:
    from viewer.session import Session

DOUBLE_CLICK_S = 0.45
"""Two clicks on one spot within this long close the polygon being drawn."""


def on_edit_mode(s: Session, value: Any, client: Any) -> None:
    ed = s.editor
    ed.enabled = bool(value)
    if client is None:
        s.panels.edit.mode.value = ed.enabled
    if not ed.enabled:
        ed.select(None)
    ed.sync_drags()
    ed.show("Edit mode on: click or drag an obstacle (Shift+click deletes it)." if ed.enabled
            else "")


def on_draw(s: Session, _value: Any, client: Any) -> None:
    ed = s.editor
    ed.select(None)
    ed.draft = []
    ed.view.show_draft(np.zeros((0, 2)))
    ed.show("**Drawing:** click the corners on the ground; click the first corner, "
            "double-click or *Close polygon* to finish.")
    s.notify(client, "Draw an obstacle", "Click its corners on the ground; click the first "
             "corner again or double-click to close it.", color="blue")


def on_cancel(s: Session, _value: Any, _client: Any) -> None:
    ed = s.editor
    if ed.draft is None:
        return
    ed.draft = None
    ed.view.show_draft(np.zeros((0, 2)))
    ed.show("Drawing cancelled.")


def _ray(origin: Any, direction: Any) -> tuple[np.ndarray, np.ndarray]:
    """A click's ray as the browser sent it, checked: (origin, direction)."""
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))):
        raise ValueError("click ray is not finite")
    return o, d


def on_edit_click(s: Session, value: Any, client: Any) -> None:
    ed = s.editor
    origin, direction, when = value
    o, d = _ray(origin, direction)
    when = float(when)
    if not math.isfinite(when):
        raise ValueError("click time is not finite")
    if d[2] >= -1e-12:
        raise ValueError("the click did not hit the ground (look down at the field)")
    ground = _on_plane(o, d, 0.0)
    if ed.draft is not None:
        _draw_click(s, ground, when, client)
    elif ed.enabled:
        ed.pick(_on_plane(o, d, ed.view.wall), ground)


def _draw_click(s: Session, p: np.ndarray, when: float, client: Any) -> None:
    ed = s.editor
    draft = ed.draft
    assert draft is not None
    xmin, ymin, xmax, ymax = s.scene.bounds
    if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
        ed.refuse(client, f"the click at ({p[0]:.4g}, {p[1]:.4g}) lies outside the field")
        return
    r = PICK_UNITS * ed.view.unit
    last_t, last_p = ed.last_click
    ed.last_click = (when, p)
    near_first = len(draft) >= 3 and math.dist(p, draft[0]) <= r
    double = (len(draft) >= 3 and 0 <= when - last_t <= DOUBLE_CLICK_S
              and math.dist(p, last_p) <= r)
    if near_first or double:
        on_close(s, None, client)
        return
    if draft and math.dist(p, draft[-1]) <= 1e-9 * r:
        return  # the same point twice (the second click of a double click on 2 corners)
    if len(draft) >= MAX_DRAWN_VERTICES:
        ed.refuse(client, f"an obstacle has at most {MAX_DRAWN_VERTICES} corners")
        return
    draft.append((float(p[0]), float(p[1])))
    ed.view.show_draft(np.array(draft))
    ed.show(f"**Drawing:** {len(draft)} corner{'s' if len(draft) != 1 else ''}; click the "
            "first corner, double-click or *Close polygon* to finish.")


def on_close(s: Session, _value: Any, client: Any) -> None:
    ed = s.editor
    if ed.draft is None:
        raise SceneError("nothing is being drawn: press Draw obstacle first")
    if len(ed.draft) < 3:
        raise SceneError(f"a polygon needs at least 3 corners, {len(ed.draft)} clicked so far")
    ring, ed.draft = np.array(ed.draft), None
    try:
        new = add_obstacle(ed.scene, ring)
    except SceneError as exc:
        ed.view.show_draft(ring, refused=True)
        ed.refuse(client, str(exc))
        return
    ed.view.show_draft(np.zeros((0, 2)))
    ed.commit(new, f"obstacle {_which(new, ring)} added", client)


def on_edit_drag(s: Session, value: Any, client: Any) -> None:
    ed = s.editor
    pos, phase = value
    i, j = ed.selected, ed.vertex
    if i is None or ed.anchor is None or ed.stack is None:
        return  # a drag of a gizmo whose selection has gone
    p = np.asarray(pos, dtype=np.float64).reshape(2)
    if not np.all(np.isfinite(p)):
        raise ValueError("gizmo position is not finite")
    ring = np.asarray(ed.stack.current.obstacles[i].exterior.coords[:-1], dtype=np.float64)
    if str(phase) != "end":
        xmin, ymin, xmax, ymax = s.scene.bounds  # the gizmo's limits: a browser keeps to them
        q = np.clip(p, (xmin, ymin), (xmax, ymax))
        moved = ring + (q - ed.anchor) if j is None else _with_vertex(ring, j, q)
        ed.view.show_ghost(moved)
        return
    ed.view.show_ghost(None)
    delta = p - ed.anchor
    if float(np.hypot(*delta)) <= 1e-9 * ed.view.unit:
        return
    try:
        if j is None:
            new = move_obstacle(ed.scene, i, float(delta[0]), float(delta[1]))
            what = f"obstacle {i + 1} moved by ({delta[0]:.3g}, {delta[1]:.3g})"
        else:
            new = move_vertex(ed.scene, i, j, p)
            what = f"corner {j + 1} of obstacle {i + 1} moved"
    except SceneError as exc:
        ed.view.place_gizmo(ed.anchor)  # back where it was
        ed.refuse(client, str(exc))
        return
    before = len(ed.stack.current.obstacles)
    ed.commit(new, what, client)
    if len(new.obstacles) == before:
        ed.select(i, j)  # keep working on it (unless a merge renumbered the obstacles)


def on_mesh_drag(s: Session, value: Any, client: Any) -> None:
    """An obstacle's body dragged: selected at the start, its ghost follows the pointer on the
    ground, and the release moves it (as a drag of its gizmo does). viser runs the callbacks
    on a thread pool, so an update may come after its end: updates count only between a
    start and an end, and every event carries the grab point, so the end needs no state."""
    ed = s.editor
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
    if not ed.enabled or ed.draft is not None:
        return
    meshes = s.drawing.layers.get("obstacles", [])
    i = next((k for k, h in enumerate(meshes) if h.name == name), None)
    if i is None:
        return  # a mesh an edit has replaced since
    if phase == "update" and ed.dragging != name:
        return
    ed.dragging = name if phase != "end" else None
    if ed.selected != i or ed.vertex is not None:
        ed.select(i)
    if phase == "start":
        return
    assert ed.anchor is not None
    pos = ed.anchor + (_drag_on_ground(g, e, c) - g[:2])
    on_edit_drag(s, (tuple(pos), phase), client)


def on_delete_at(s: Session, value: Any, client: Any) -> None:
    """Shift+click in edit mode: delete the obstacle under the pointer."""
    ed = s.editor
    o, d = _ray(*value)
    if not ed.enabled or ed.draft is not None or ed.stack is None or d[2] >= -1e-12:
        return
    hit = obstacle_under(ed.stack.current, _on_plane(o, d, ed.view.wall), _on_plane(o, d, 0.0))
    if hit is None:
        ed.show("Shift+click on an obstacle to delete it.")
        return
    ed.select(hit)
    on_delete(s, None, client)  # as if selected and Delete pressed


def on_delete(s: Session, _value: Any, client: Any) -> None:
    ed = s.editor
    if ed.selected is None:
        raise SceneError("select an obstacle first (edit mode on, then click it)")
    i = ed.selected
    new = delete_obstacle(ed.scene, i)
    ed.commit(new, f"obstacle {i + 1} deleted", client)


def on_undo(s: Session, _value: Any, client: Any) -> None:
    ed = s.editor
    assert ed.stack is not None
    ed.adopt(ed.stack.undo(), f"undone ({ed.stack.depth} more to undo)", client)


def on_redo(s: Session, _value: Any, client: Any) -> None:
    ed = s.editor
    assert ed.stack is not None
    ed.adopt(ed.stack.redo(), "redone", client)


def on_radius(s: Session, value: Any, client: Any) -> None:
    ed = s.editor
    r = float(value)
    slider = s.panels.edit.radius
    current = float(ed.stack.current.radius) if ed.stack else 0.0
    if not (math.isfinite(r) and 0.0 <= r <= float(slider.max)):
        slider.value = current
        raise ValueError(f"robot radius must be in 0..{slider.max:g}, got {r}")
    if abs(r - current) <= 1e-12:
        return
    try:
        new = ed.scene.with_radius(r)
    except SceneError as exc:
        slider.value = current
        ed.refuse(client, str(exc))
        return
    ed.commit(new, f"robot radius {r:g}", client)


EDITING = {
    "edit_mode": on_edit_mode, "draw": on_draw, "cancel": on_cancel,
    "edit_click": on_edit_click, "close": on_close, "edit_drag": on_edit_drag,
    "mesh_drag": on_mesh_drag, "delete_at": on_delete_at,
    "delete": on_delete, "undo": on_undo, "redo": on_redo, "radius": on_radius,
    **edit_files.FILES,
}
"""Handlers of the edit requests (looked up by :func:`viewer.handlers.serve`)."""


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
    hit = _obstacle_at(scene, ring[0])
    return (hit if hit is not None else len(scene.obstacles) - 1) + 1
