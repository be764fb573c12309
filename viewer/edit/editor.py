"""Edit mode of one session: the edit stack, the polygon being drawn, the selection, autosave.

The geometry is :mod:`planner.scene.edit` (pure, validated like a scene file); this module keeps the
:class:`~planner.scene.edit.EditStack`, rebuilds the problem and restarts the run after every edit,
and autosaves the edited scene into the user scene directory (:mod:`planner.formats.userscenes`)
once the user pauses. The handlers that turn clicks and drags into edits are in
:mod:`viewer.edit.handlers`, those of files (save, download, upload, random) in
:mod:`viewer.edit.files`. Everything here runs in the session's worker (one writer), except
:meth:`Editor.flush` when a tab closes (its worker has stopped by then).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely

from planner.formats.userscenes import UserScenes
from planner.runs.problem import Problem, problem_for
from planner.scene.cspace import inflated_outlines
from planner.scene.edit import EditStack
from planner.scene.errors import SceneError
from planner.scene.model import Scene
from viewer.edit.view import EditView

if TYPE_CHECKING:
    from viewer.session import Session

log = logging.getLogger("antlink.viewer")

QUIET_S = 1.5
"""Autosave once no edit came for this long (a burst of edits is written once)."""
PICK_UNITS = 3.0
"""Click radius (in the drawing's unit, 1/200 of the field) for corners and closing."""


class Editor:
    """Edit state of one session: the stack, the polygon being drawn, the selection."""

    def __init__(self, session: Session, api: Any, store: UserScenes | None) -> None:
        self.session = session
        self.view = EditView(api)
        self.store = store
        self.stack: EditStack | None = None
        self.enabled = False
        self.draft: list[tuple[float, float]] | None = None  # corners while drawing
        self.selected: int | None = None
        self.vertex: int | None = None
        self.anchor: np.ndarray | None = None  # where the gizmo was put on selection
        self.last_click = (-math.inf, np.zeros(2))
        self.entry: str | None = None  # this session's autosave entry
        self.due = False  # an edit not yet autosaved
        self.pending: tuple[Scene | None, str | None] = (None, None)  # what to autosave
        self.edits = 0
        self.last_edit_s = math.nan  # handler time of the last edit (edit -> new route)
        self.committing = False
        self._timer: threading.Timer | None = None
        self.dragging: str | None = None  # the mesh whose body is being dragged
        self._draggable: dict[int, Any] = {}  # the meshes that carry the drag callback

    # ------------------------------------------------------------------ hooks
    @property
    def wants_clicks(self) -> bool:
        return self.enabled or self.draft is not None

    @property
    def scene(self) -> Scene:
        """The scene being edited, with the run's S and T."""
        assert self.stack is not None
        session = self.session
        ends = session.endpoints
        return replace(self.stack.current, start=ends["S"], target=ends["T"])

    def scene_loaded(self, scene: Scene) -> None:
        """Session.load built a scene: new nodes; a new stack unless an edit loaded it."""
        d = self.session.drawing
        if self.view.build(scene.bounds, d.unit, d.wall):
            self.view.gizmo.on_update(self._gizmo_cb)
        if not self.committing:
            self.flush()
            self.stack = EditStack(scene)
            self.entry = None
            self.draft = None
        self.selected = self.vertex = None
        self.sync_drags()
        self.view.show_inflated(_inflated(scene))
        panel = self.session.panels.edit
        b = scene.bounds
        panel.show_radius(scene.radius, max(b[2] - b[0], b[3] - b[1]))
        self.show()

    def _gizmo_cb(self, event: Any) -> None:
        pos = tuple(float(v) for v in list(event.target.position)[:2])
        self.session.record("edit_drag", (pos, str(event.phase)), event.client)

    def _mesh_drag_cb(self, event: Any) -> None:
        """An obstacle's body dragged (edit mode): where it was grabbed, where the pointer is
        on viser's camera-facing drag plane, and the camera (to bring it down to the ground)."""
        cam = getattr(getattr(event.client, "camera", None), "position", None)
        self.session.request("mesh_drag", (str(event.target.name), tuple(event.start_position),
                                     tuple(event.end_position),
                                     None if cam is None else tuple(cam), str(event.phase)),
                       event.client)

    def sync_drags(self) -> None:
        """Obstacle meshes are draggable exactly while edit mode is on (outside it a drag on
        an obstacle turns the camera, as anywhere else)."""
        meshes = {id(mesh): mesh for mesh in self.session.drawing.layers.get("obstacles", [])}
        # By identity (an id alone may be a freed mesh's): meshes removed since drop out.
        held: dict[int, Any] = {key: mesh for key, mesh in self._draggable.items()
                                if meshes.get(key) is mesh}
        if not self.enabled:
            for mesh in held.values():
                mesh.remove_drag_callback("all")
            self._draggable = {}
            return
        self._draggable = held
        for key, mesh in meshes.items():
            if key not in held:
                mesh.on_drag(self._mesh_drag_cb)
                held[key] = mesh

    def show(self, status: str | None = None) -> None:
        """Buttons enabled for what can be done; the status line."""
        panel = self.session.panels.edit
        stack = self.stack
        panel.show_state(drawing=self.draft is not None, selected=self.selected is not None,
                         can_undo=bool(stack and stack.can_undo),
                         can_redo=bool(stack and stack.can_redo))
        if status is not None:
            panel.status.content = status

    # ------------------------------------------------------------------ edits
    def commit(self, new: Scene, what: str, client: Any) -> None:
        """Record an edit and show it: new links, cells, route, a restarted colony."""
        assert self.stack is not None
        self.stack.apply(new)
        self.adopt(new, what, client)

    def adopt(self, scene: Scene, what: str, client: Any) -> None:
        """Make ``scene`` (the stack's current one) the session's scene."""
        session = self.session
        t0 = time.perf_counter()
        ends = session.endpoints
        try:  # S/T are a query: keep the user's unless the scene refuses them (an undo)
            scene.with_endpoints(ends["S"], ends["T"])
            start, target = ends["S"], ends["T"]
        except SceneError:
            start, target = scene.start, scene.target
        problem = _problem(scene, session.problem)
        if self.store is not None and self.entry is None:
            self.entry = self.store.new_autosave(scene.name)
        # The new route at once, the colony starting on it: planned without the Dijkstra
        # animation (whose recorded trace costs ~0.1 s on forest); later re-plans (S/T moves)
        # animate again as the checkbox says.
        self.committing = True
        try:
            session.load(problem, start=start, target=target,
                         entry=self.entry or f"{scene.name} (edited)", animate=False)
        finally:
            self.committing = False
        run = session.run
        assert run is not None
        run.animate = session.view_state.animate
        self.last_edit_s = time.perf_counter() - t0
        self.edits += 1
        route = run.route
        length = (f"route {route.dijkstra.length:.1f}" if route is not None and route.reachable
                  else "no path")
        links = len(problem.free_space.links)
        self.show(f"**Scene edited: colony restarted.** {what}: {links} link lines, {length} "
                  f"({1000 * self.last_edit_s:.0f} ms)")
        session.notify(client, "Scene edited: colony restarted",
                 f"{what}; link lines, cells, route and colony rebuilt.", color="blue")
        self.schedule()

    def refuse(self, client: Any, why: str) -> None:
        """A refused edit: one line in the log, a notification; the scene is unchanged."""
        log.warning("%s: edit refused: %.200s", self.session.name, why)
        self.session.notify(client, "Edit refused", why)
        self.show(f"*Refused:* {why}")

    # ------------------------------------------------------------------ selection
    def select(self, i: int | None, vertex: int | None = None) -> None:
        scene = self.stack.current if self.stack is not None else None
        if scene is None or i is None or not 0 <= i < len(scene.obstacles):
            self.selected = self.vertex = self.anchor = None
            self.view.show_selection(None)
            self.view.place_gizmo(None)
            self.show()
            return
        poly = scene.obstacles[i]
        ring = np.asarray(poly.exterior.coords[:-1], dtype=np.float64)
        if vertex is not None and not 0 <= vertex < len(ring):
            vertex = None
        self.selected, self.vertex = i, vertex
        if vertex is None:
            c = poly.centroid
            if not poly.contains(c):  # a concave obstacle: keep the gizmo on it
                c = poly.representative_point()
            self.anchor = np.array([c.x, c.y])
            what = (f"obstacle {i + 1} selected: drag it (or its gizmo) to move it, click a "
                    "corner to move that corner, Shift+click deletes it")
        else:
            self.anchor = ring[vertex].copy()
            what = f"corner {vertex + 1} of obstacle {i + 1}: drag the gizmo to move it"
        self.view.show_selection(ring, vertex)
        self.view.place_gizmo(self.anchor)
        self.show(what)

    def pick(self, top: np.ndarray, ground: np.ndarray) -> None:
        """A click in edit mode: a corner of the selection, else an obstacle, else nothing."""
        scene = self.stack.current if self.stack is not None else None
        if scene is None:
            return
        r = PICK_UNITS * self.view.unit
        if self.selected is not None and self.selected < len(scene.obstacles):
            ring = np.asarray(scene.obstacles[self.selected].exterior.coords[:-1])
            d = np.minimum(np.hypot(*(ring - top).T), np.hypot(*(ring - ground).T))
            j = int(np.argmin(d))
            if d[j] <= r:
                self.select(self.selected, j)
                return
        self.select(obstacle_under(scene, top, ground))

    # ------------------------------------------------------------------ autosave
    def schedule(self) -> None:
        """Autosave after QUIET_S without another edit (a burst of edits is written once).

        The scene to write is taken now, with S and T as they are now: by the time it is
        written (or flushed while another scene loads) the run may be another scene's.
        """
        self.due = True
        self.pending = (self.scene, self.entry)
        if self._timer is not None:
            self._timer.cancel()
        self._timer = threading.Timer(QUIET_S, self.session.request, ("autosave",))
        self._timer.daemon = True
        self._timer.start()

    def write(self) -> None:
        """Write the autosave now if an edit is pending."""
        scene, entry = self.pending
        if not self.due or self.store is None or scene is None or entry is None:
            return
        self.due = False
        try:
            self.store.autosave(scene, entry)
        except OSError as exc:
            log.warning("%s: autosave failed: %s", self.session.name, exc)
            self.session.notify(None, "Autosave failed", f"{self.store.dir}: {exc}")
            return
        if self.session.is_worker():
            self.session.show_choices()

    def flush(self) -> None:
        """Write a pending autosave at once (the tab closes, another scene loads)."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self.write()


def open_scene(session: Session, scene: Scene, entry: str | None, client: Any, what: str) -> None:
    """A new base scene (upload, random): a fresh run and edit stack."""
    session.view_state.playing = False
    session.load(problem_for(scene), start=scene.start, target=scene.target,
           entry=entry or scene.name)
    session.show_choices()
    session.notify(client, "Scene opened", f"{what}" + (f": {entry}" if entry else ""),
             color="blue")
    session.editor.show(f"Opened {what}.")


def obstacle_under(scene: Scene, top: np.ndarray, ground: np.ndarray) -> int | None:
    """The obstacle a click ray meets: at the obstacles' top face, else at the ground."""
    for p in (top, ground):
        hit = obstacle_at(scene, p)
        if hit is not None:
            return hit
    return None


def obstacle_at(scene: Scene, p: np.ndarray) -> int | None:
    """The lowest-numbered obstacle covering point ``p`` (None: free ground)."""
    if not scene.obstacles:
        return None
    hits = shapely.STRtree(np.array(scene.obstacles, dtype=object)).query(
        shapely.points(p), predicate="intersects")
    return int(min(hits)) if len(hits) else None


def _inflated(scene: Scene) -> list[Any]:
    return list(inflated_outlines(scene)) if scene.radius > 0.0 else []


def _problem(scene: Scene, base: Problem) -> Problem:
    """The problem of an edited scene: links rebuilt only around what changed."""
    return problem_for(scene, base=base)
