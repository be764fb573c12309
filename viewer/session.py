"""One viewer session (a browser tab, or the shared one): a run, its GUI, its one worker.

The session is the composition root: a :class:`planner.runs.run.Run` (the stepping, viewer-free),
its :class:`~viewer.state.ViewState` (how the run is shown and paced), a
:class:`~viewer.requests.RequestQueue` the callbacks write to, a
:class:`~viewer.draw.drawing.Drawing` (the scene nodes), the :class:`~viewer.panels.Panels` (the
controls, given callbacks that record requests), the :class:`~viewer.edit.editor.Editor`, a
:class:`~viewer.render.Renderer` (drawing within the frame budget) and one
:class:`~viewer.worker.Worker` thread, the only thing that touches the run and the only writer of
the session's handles. Requests are served by the handlers of :mod:`viewer.dispatch`'s table;
they change the run and the view state through the session's small methods (``load``,
``after_plan``, ``mark_dirty``, ``notify``, ...), never its attributes.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from planner.colony.colony import Colony
from planner.colony.params import ColonyParams
from planner.colony.snapshot import ColonySnapshot
from planner.formats.userscenes import UserScenes
from planner.freespace.graph import link_name
from planner.runs.problem import Problem, problem_for, scene_names
from planner.runs.run import Phase, Run, RunState
from planner.scene.model import Scene
from planner.search.route import Route
from viewer import dispatch, handlers
from viewer.draw.drawing import Drawing
from viewer.edit.editor import Editor
from viewer.pacing import Pacer, StepRate
from viewer.panels import Panels
from viewer.render import Renderer
from viewer.requests import RequestQueue
from viewer.state import DEFAULT_SPEED, ViewState
from viewer.stats import StatsView
from viewer.worker import Worker

log = logging.getLogger("antlink.viewer")


def _probe(owner: str, name: str) -> Any:
    """A read-only attribute of the session reading ``self.<owner>.<name>``."""
    return property(lambda self: getattr(getattr(self, owner), name),
                    doc=f"``{owner}.{name}`` (read-only)")


class Session:
    """A run (scene + S/T + colony), its drawing and its GUI, and the worker serving them.

    Args:
        scene_api, gui_api: where to draw (``client.scene``/``client.gui`` for a per-tab
            session, ``server.scene``/``server.gui`` for the shared one).
        scene: the initial scene.
        clients: returns the clients that see this session (notifications with no obvious
            addressee, camera presets).
        atomic: context manager factory grouping a frame's assignments.
        name: for log messages.
        start, target: S and T instead of the scene's (``serve --start/--target``).
        store: the user scene directory (autosaves, Save as, uploads; None: none).
    """

    def __init__(self, scene_api: Any, gui_api: Any, scene: Scene, *,
                 clients: Callable[[], list[Any]], atomic: Callable[[], Any],
                 name: str = "session", shared: bool = False,
                 params: ColonyParams | None = None,
                 start: tuple[float, float] | None = None,
                 target: tuple[float, float] | None = None,
                 store: UserScenes | None = None) -> None:
        self.name = name
        self.store = store
        self.entry = scene.name  # what the scene picker shows (a user scene: user/<stem>)
        self.shared = shared
        self.clients = clients
        self.atomic = atomic
        self.queue = RequestQueue()
        self.pacer = Pacer()
        self.view_state = ViewState()
        self.rate = StepRate()
        self.errors = 0
        self._closed_endpoints: dict[str, tuple[float, float]] = {}
        self.worker = Worker(self)
        # Until the worker starts, the constructing thread is the session's writer: its GUI
        # writes fire callbacks synchronously, which must not come back as requests.
        self._writer: threading.Thread | None = threading.current_thread()
        self.problem: Problem = problem_for(scene)
        self.run: Run | None = None
        self.drawing = Drawing(scene_api)
        self.panels = Panels(gui_api, self.record, self.press, scene_names=self.scene_choices(),
                             scene_name=scene.name, params=params or ColonyParams(),
                             speed=DEFAULT_SPEED, visible_layers=self.drawing.visible,
                             shared=shared, bounds=scene.bounds)
        self.editor = Editor(self, scene_api, store)
        scene_api.on_click()(self._click_cb)
        scene_api.on_click(modifier="shift")(self._shift_click_cb)
        self.renderer = Renderer(self, StatsView(self.panels.status, self.panels.stats,
                                                 self.panels.legends, self.panels.plot,
                                                 self.panels.sets))
        self.params0 = params or ColonyParams()
        # Build the first scene synchronously so a fresh client sees it at once.
        self.load(self.problem, start=start if start is not None else scene.start,
                  target=target if target is not None else scene.target)

    # ------------------------------------------------------------------ read-only views
    @property
    def state(self) -> RunState | None:
        """The run's current state (None before the first scene is loaded)."""
        return self.run.state if self.run is not None else None

    @property
    def scene(self) -> Scene:
        return self.problem.scene

    @property
    def phase(self) -> str:
        """"dijkstra" | "colony" | "done" | "nopath"."""
        return self.run.phase.value if self.run is not None else "dijkstra"

    @property
    def params(self) -> ColonyParams:
        return self.run.params if self.run is not None else self.params0

    @property
    def route(self) -> Route | None:
        return self.run.route if self.run is not None else None

    @property
    def colony(self) -> Colony | None:
        return self.run.colony if self.run is not None else None

    @property
    def snapshot(self) -> ColonySnapshot | None:
        return self.run.snapshot if self.run is not None else None

    @property
    def iteration(self) -> int:
        """The colony's current iteration (0 before the colony starts)."""
        return self.run.iteration if self.run is not None else 0

    @property
    def iterations_done(self) -> int:
        return self.run.iterations_done if self.run is not None else 0

    @property
    def dstep_i(self) -> int:
        """Dijkstra steps shown so far."""
        return self.run.state.dijkstra_index if self.run is not None else 0

    @property
    def endpoints(self) -> dict[str, tuple[float, float]]:
        run = self.run
        return self._closed_endpoints if run is None else {"S": run.start, "T": run.target}

    @property
    def playing(self) -> bool:
        """True while the session advances on its own."""
        return self.view_state.playing

    # Read-only probes of the view state (tests and benchmarks wait on them); the handlers
    # change them through ``view_state``.
    speed = _probe("view_state", "speed")
    animate = _probe("view_state", "animate")
    revealed = _probe("view_state", "revealed")
    lane = _probe("view_state", "lane")
    cursor = _probe("view_state", "cursor")
    lesson = _probe("view_state", "lesson")
    inspecting = _probe("view_state", "inspecting")
    placing = _probe("view_state", "placing")
    walk = _probe("view_state", "walk")
    # ... and of the renderer's bookkeeping
    dirty = _probe("renderer", "dirty")
    draw_count = _probe("renderer", "draw_count")
    drawn_dj = _probe("renderer", "drawn_dj")
    drawn_colony = _probe("renderer", "drawn_colony")

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> Session:
        """Start the worker thread."""
        self._writer = self.worker.thread
        self.worker.start()
        return self

    def close(self, timeout: float = 2.0) -> None:
        """Stop the worker (and wait for it): the session draws nothing afterwards."""
        self.queue.close()
        self.view_state.leave_budget()
        thread = self.worker.thread
        if thread.is_alive() and threading.current_thread() is not thread:
            thread.join(timeout)
        self.editor.flush()  # an edit made just before the tab closed is not lost

    @property
    def alive(self) -> bool:
        """True while the worker thread runs."""
        return self.worker.thread.is_alive()

    def is_worker(self) -> bool:
        """True in the worker thread: its own GUI writes fire callbacks that must be ignored."""
        return threading.current_thread() is self._writer

    def request(self, kind: str, value: Any = None, client: Any = None,
                once: bool = False) -> None:
        """Record a request from a callback; the worker serves it. Never blocks for long.
        ``once``: unless one of this kind already waits (:meth:`RequestQueue.put`)."""
        self.queue.put(kind, value, client, once)

    def record(self, kind: str, value: Any = None, client: Any = None) -> None:
        """A control's callback: record a request, unless the session's own write fired it."""
        if not self.is_worker():
            self.queue.put(kind, value, client)

    def press(self, kind: str, client: Any = None) -> None:
        """A key's callback: its button's request, unless one already waits."""
        self.queue.put(kind, None, client, once=True)

    def wait_idle(self, timeout: float = 5.0) -> bool:
        """Wait until nothing is pending or undrawn (tests, benchmarks). True if it got there."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.queue.cond:
                if not (self.queue.has_pending() or self.worker.busy
                        or not self.renderer.idle):
                    return True
            time.sleep(0.005)
        return False

    # ------------------------------------------------------------------ used by handlers
    def serve(self, kind: str, value: Any, client: Any) -> None:
        """Serve one request now (the worker; a handler serving part of its request)."""
        dispatch.serve(self, kind, value, client)

    def count_error(self) -> None:
        """A request or a step failed unexpectedly (logged with its traceback)."""
        self.errors += 1

    def mark_dirty(self, stats_only: bool = False) -> None:
        """Something changed: the renderer redraws it (only the numbers if ``stats_only``)."""
        self.renderer.mark_dirty(stats_only)

    def release_run(self) -> None:
        """The worker stops: drop the run (a closed tab's colony can be tens of MB), keep S/T."""
        self._closed_endpoints = self.endpoints
        self.run = None

    def notify(self, client: Any, title: str, body: str, color: str = "red") -> None:
        """A notification to ``client`` (None: every client of the session)."""
        targets = [client] if client is not None else self.clients()
        for browser in targets:
            try:
                browser.add_notification(title, body[:300], auto_close_seconds=5.0, color=color)
            except Exception:  # the client may just have gone
                log.debug("notification to a closed client dropped", exc_info=True)

    def scene_choices(self) -> list[str]:
        """The scene picker's entries: shipped scenes, then the user's (``user/<stem>``)."""
        names = scene_names() + (self.store.entries() if self.store is not None else [])
        return names if self.entry in names else [*names, self.entry]

    def show_choices(self, entry: str | None = None) -> None:
        """Show the scene picker's entries (user scenes come and go); ``entry``: the scene is
        listed under this name from now on (Save as)."""
        if entry is not None:
            self.entry = entry
        self.panels.show_choices(self.scene_choices(), self.entry)

    def load(self, problem: Problem, start: tuple[float, float] | None = None,
             target: tuple[float, float] | None = None, entry: str | None = None,
             animate: bool | None = None) -> None:
        """Adopt a scene: drawing, a new run (S/T from the scene unless given); ``entry`` is
        its scene picker entry (default: its name); ``animate`` whether the new run animates
        its Dijkstra search (default: as the view state says; an edit's run does not)."""
        scene = problem.scene
        s, t = (start if start is not None else scene.start,
                target if target is not None else scene.target)
        start_xy, target_xy = (float(s[0]), float(s[1])), (float(t[0]), float(t[1]))
        race = self.run.params_b if self.run is not None else None  # a race goes on
        if animate is None:
            animate = self.view_state.animate
        run = Run(problem.free_space, start_xy, target_xy, self.params, animate=animate,
                  params_b=race)
        self.problem = problem
        self.view_state.snap_backs.clear()
        with self.atomic():  # the browser shows the new scene whole, in one update
            if self.drawing.build_scene(scene, problem.free_space,
                                        keep=self.editor.committing):
                for key, gizmo in self.drawing.gizmos.items():
                    gizmo.on_update(self._gizmo_cb(key))
            self.run = run
            self.entry = entry or scene.name
            self.panels.show_scene(scene, self.drawing.visible, self.entry)
            self.editor.scene_loaded(scene)
            self.after_plan()
        if self.drawing.visible["visibility"]:
            handlers.show_visibility(self)

    def after_plan(self, dragged: str | None = None) -> None:
        """A new route (or none): redraw it all, tell about a lost path, show S/T.

        ``dragged``: the end point whose gizmo the user is dragging. Its gizmo is left where
        it is: viser's drag callbacks read the gizmo's position when they run (on a thread
        pool), so writing back the position just planned could pull the gizmo behind the
        pointer and make the drag end where an earlier update was.
        """
        run = self.run
        assert run is not None
        self.drawing.set_route(run.route, self.view_state.revealed)
        self.renderer.forget()
        self.view_state.cursor = None
        self.panels.show_endpoints(run.start, run.target)
        names = self.link_names()
        if self.view_state.inspecting not in names:
            self.view_state.inspecting = None
        self.panels.show_links(names)
        for key, xy in (("S", run.start), ("T", run.target)):
            if key == dragged:
                self.drawing.mark_endpoint(key, True)
            else:
                self.drawing.set_endpoint(key, xy, valid=True)
        if run.phase is Phase.NOPATH:
            self.view_state.playing = False
        self.mark_dirty()
        self.pacer.now()

    def link_names(self) -> list[str]:
        """V names of the links the current route crosses, in order."""
        route = self.route
        return [] if route is None else [link_name(i) for i in route.link_ids]

    def _click_cb(self, event: Any) -> None:
        if self.view_state.placing is not None:  # clicks only matter while click-to-place is armed
            self.request("click", (event.ray_origin, event.ray_direction), event.client)
        elif self.editor.wants_clicks:  # or while editing (the time tells a double click)
            self.request("edit_click", (event.ray_origin, event.ray_direction,
                                        time.monotonic()), event.client)

    def _shift_click_cb(self, event: Any) -> None:
        if self.editor.enabled:  # Shift+click deletes an obstacle in edit mode
            self.request("delete_at", (event.ray_origin, event.ray_direction), event.client)

    def _gizmo_cb(self, key: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if event.phase == "start":  # no new position yet; and viser may run this last
                return
            pos = tuple(float(v) for v in list(event.target.position)[:2])
            # dragged: the gizmo is where the user holds it; the worker must not write it back
            self.request("move", (key, pos, event.phase == "end", True), event.client)
        return cb

    def export(self) -> dict[str, Any]:
        """The scene (with this S/T) as a scene file, the run's results under "results"."""
        from planner.runs.result import result_dict

        run = self.run
        assert run is not None
        return result_dict(self.scene, self.problem.free_space.links, run.state, run.start,
                           run.target)
