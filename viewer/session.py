"""One planning session: its problem, parameters, colony and the one thread that acts on them.

Why a worker thread per session: viser runs plain callbacks on a shared 32-thread pool, where
they can run concurrently and out of order (a slider drag fires dozens). If callbacks planned or
stepped, two could step one colony at once and a slow re-plan would hold a pool thread. So the
callbacks only *record* a request (:meth:`Session.request`, a dict write under a lock, latest
value wins), and one worker per session serves the requests, plans, steps and draws. It is also
the only writer of the session's scene and GUI handles (viser does not lock concurrent writes
to one handle).

The worker sleeps on a condition variable when there is nothing to do (paused, nothing pending):
an idle server costs ~0 CPU. While playing it steps at the chosen speed and draws at most
``DRAW_HZ`` times a second, whatever the speed: many iterations per frame when fast.

Nothing a browser sends may kill the worker: every request is served inside ``try``, failures
become a notification to the browser that asked.
"""

from __future__ import annotations

import collections
import json
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from planner.aco import Colony, ColonySnapshot
from planner.dijkstra import DijkstraStep, dijkstra_steps
from planner.freespace import FreeSpace, build_free_space
from planner.optimum import visibility_graph
from planner.params import PARAMS_BY_NAME, ColonyParams, validate_viewer_value
from planner.route import Route, plan_route
from planner.scene import Scene, SceneError, list_scenes, load_scene
from viewer.drawing import Drawing, lift
from viewer.panels import Panels, control_value

log = logging.getLogger("antlink.viewer")

DRAW_HZ = 30.0
"""Upper bound on redraws per second of one session (viser sends in ~1/60 s windows anyway)."""
STATS_HZ = 8.0
"""Upper bound on stats/plot updates per second (text and plot re-layouts are costlier)."""
TOTAL_DRAW_HZ = 150.0
TOTAL_STATS_HZ = 40.0
MIN_DRAW_HZ = 10.0
MIN_STATS_HZ = 2.0
"""Frame budgets shared by all playing sessions of the process. A frame costs ~2 ms of
Python and an iteration ~0.6 ms (paper scene, 40 ants): with ten sessions playing, 30 frames
per second each would leave no CPU for the colonies, so the per-session rates shrink as more
sessions play, down to the floors."""


class _Playing:
    """The set of sessions currently playing, for the shared frame budget."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._ids: set[int] = set()

    def set(self, session_id: int, playing: bool) -> None:
        with self._lock:
            (self._ids.add if playing else self._ids.discard)(session_id)

    def count(self) -> int:
        with self._lock:
            return len(self._ids)


PLAYING = _Playing()


def frame_rates() -> tuple[float, float]:
    """(draws per second, stats updates per second) each playing session may use now."""
    n = max(1, PLAYING.count())
    return (max(MIN_DRAW_HZ, min(DRAW_HZ, TOTAL_DRAW_HZ / n)),
            max(MIN_STATS_HZ, min(STATS_HZ, TOTAL_STATS_HZ / n)))
DIJKSTRA_HZ = 6.0
"""Dijkstra animation speed cap (steps per second): slow enough to follow N -> M."""
SNAP_BACK_S = 0.6
"""An invalid S/T position without a drag end is reverted after this long."""
DEFAULT_SPEED = 20

# Request kinds whose values accumulate instead of the latest one winning.
_LIST_KINDS = frozenset({"param", "layer", "view", "export", "step", "move"})


_PROBLEMS: dict[Any, tuple[Scene, FreeSpace]] = {}
_PROBLEMS_LOCK = threading.Lock()


def problem_for(scene: Scene | str) -> tuple[Scene, FreeSpace]:
    """The (shared) Scene object and FreeSpace for a scene or a scene name.

    Building the free space of a big scene takes seconds (forest: ~3 s), and every tab of a
    class opens the same scenes: sessions share one immutable Scene/FreeSpace per scene, which
    also lets the planner's per-scene caches (visibility graph) serve every session.
    """
    key = scene if isinstance(scene, str) else (scene.source, scene.name, id(scene))
    with _PROBLEMS_LOCK:
        hit = _PROBLEMS.get(key)
    if hit is not None:
        return hit
    loaded = load_scene(scene) if isinstance(scene, str) else scene
    hit = (loaded, build_free_space(loaded))
    with _PROBLEMS_LOCK:
        if len(_PROBLEMS) > 32:
            _PROBLEMS.clear()
        hit = _PROBLEMS.setdefault(key, hit)
        # Keep the Scene object alive so an id() key is never reused by another scene.
        _PROBLEMS.setdefault(("alive", id(hit[0])), hit)
    return hit


def scene_names() -> list[str]:
    """Names of the shipped scenes (file stems), for the scene picker."""
    try:
        return [p.stem for p in list_scenes()]
    except Exception:  # a broken install must not stop the viewer
        log.exception("listing scenes failed")
        return []


class Session:
    """A problem (scene + S/T), colony parameters, a colony, its drawing and its GUI.

    Args:
        scene_api, gui_api: where to draw (``client.scene``/``client.gui`` for a per-tab
            session, ``server.scene``/``server.gui`` for the shared one).
        scene: the initial scene.
        clients: returns the clients that see this session (for notifications with no
            obvious addressee and for camera presets).
        atomic: context manager factory grouping a frame's assignments (``client.atomic`` or
            ``server.atomic``).
        name: for log messages.
    """

    def __init__(self, scene_api: Any, gui_api: Any, scene: Scene, *,
                 clients: Callable[[], list[Any]], atomic: Callable[[], Any],
                 name: str = "session", shared: bool = False,
                 params: ColonyParams | None = None) -> None:
        self.name = name
        self.shared = shared
        self._clients = clients
        self._atomic = atomic
        self.scene: Scene = scene
        self.params: ColonyParams = params or ColonyParams()
        self.free_space: FreeSpace | None = None
        self.route: Route | None = None
        self.colony: Colony | None = None
        self.snapshot: ColonySnapshot | None = None
        self.visibility_edges: np.ndarray | None = None
        self.dsteps: list[DijkstraStep] = []
        self.dstep_i = 0
        self.phase = "dijkstra"  # "dijkstra" | "colony" | "done" | "nopath"
        self._playing = False
        self.speed = float(DEFAULT_SPEED)
        self.unlimited = False
        self.animate = True
        self.endpoints: dict[str, tuple[float, float]] = {
            "S": tuple(map(float, scene.start)), "T": tuple(map(float, scene.target))}
        self.iterations_done = 0  # colony iterations stepped by this session (all routes)
        self.draw_count = 0
        self.errors = 0
        self._rate: collections.deque[float] = collections.deque(maxlen=400)
        self._next_step = 0.0
        self._last_draw = 0.0
        self._last_stats = 0.0
        self._dirty = True
        self._stats_dirty = True
        self._snap_deadline: dict[str, tuple[float, Any]] = {}
        self._view_nudge = 0

        self._cond = threading.Condition()
        self._pending: dict[str, Any] = {}
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name=f"antlink-{name}", daemon=True)

        self.drawing = Drawing(scene_api)
        self.panels = Panels(gui_api, self, scene_names=scene_names() or [scene.name],
                             scene_name=scene.name, params=self.params, speed=DEFAULT_SPEED,
                             visible_layers=self.drawing.visible, shared=shared)
        # Build the first scene synchronously so a fresh client sees it at once.
        self._load(scene)

    # ------------------------------------------------------------------ public
    @property
    def playing(self) -> bool:
        """True while the session advances on its own."""
        return self._playing

    @playing.setter
    def playing(self, value: bool) -> None:
        self._playing = bool(value)
        PLAYING.set(id(self), self._playing)

    def start(self) -> Session:
        """Start the worker thread."""
        self._thread.start()
        return self

    def close(self, timeout: float = 2.0) -> None:
        """Stop the worker (and wait for it): the session draws nothing afterwards."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        PLAYING.set(id(self), False)
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        """True while the worker thread runs."""
        return self._thread.is_alive()

    def is_worker(self) -> bool:
        """True in the worker thread: its own GUI writes fire callbacks that must be ignored."""
        return threading.current_thread() is self._thread

    def request(self, kind: str, value: Any = None, client: Any = None) -> None:
        """Record a request from a callback; the worker serves it. Never blocks for long."""
        with self._cond:
            if kind in _LIST_KINDS:
                self._pending.setdefault(kind, []).append((value, client))
            else:
                if kind in ("play", "pause"):  # the later of Play and Pause wins
                    self._pending.pop("pause" if kind == "play" else "play", None)
                self._pending[kind] = (value, client)
            self._cond.notify_all()

    def wait_idle(self, timeout: float = 5.0) -> bool:
        """Wait until no request is pending (tests and benchmarks). True if it got there."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self._cond:
                if not (self._pending or self._busy or self._dirty or self._stats_dirty):
                    return True
            time.sleep(0.005)
        return False

    _busy = False

    @property
    def iteration(self) -> int:
        """The colony's current iteration (0 before the colony starts)."""
        return self.snapshot.iteration if self.snapshot is not None else 0

    def iterations_per_second(self) -> float:
        """Colony iterations per second over the last second."""
        now = time.monotonic()
        recent = [t for t in list(self._rate) if now - t <= 1.0]
        return float(len(recent))

    # ------------------------------------------------------------------ worker
    def _run(self) -> None:
        try:
            self._loop()
        finally:
            self._release()

    def _release(self) -> None:
        """Drop what the run holds (a closed tab's colony can be tens of MB)."""
        self.colony = None
        self.snapshot = None
        self.dsteps = []
        self._pending = {}

    def _loop(self) -> None:
        while True:
            with self._cond:
                if self._stopping:
                    return
                if not self._pending:
                    timeout = self._timeout()
                    if timeout is None or timeout > 0:
                        self._cond.wait(timeout)
                if self._stopping:
                    return
                pending, self._pending = self._pending, {}
                self._busy = True
            try:
                self._serve(pending)
                self._tick()
            except Exception:  # never let the worker die; the session keeps serving
                self.errors += 1
                log.exception("%s: worker error", self.name)
                time.sleep(0.05)
            finally:
                self._busy = False

    def _timeout(self) -> float | None:
        now = time.monotonic()
        waits: list[float] = []
        if self.playing:
            waits.append(self._next_step - now)
        draw_hz, stats_hz = frame_rates()
        if self._dirty:
            waits.append(self._last_draw + 1.0 / draw_hz - now)
        if self._stats_dirty:
            waits.append(self._last_stats + 1.0 / stats_hz - now)
        for deadline, _ in self._snap_deadline.values():
            waits.append(deadline - now)
        if not waits:
            return None
        return max(0.0, min(waits))

    def _serve(self, pending: dict[str, Any]) -> None:
        # Order matters: a scene change invalidates moves; params before a step.
        order = ("scene", "reset", "move", "param", "speed", "unlimited", "animate", "layer",
                 "pause", "play", "step", "view", "export")
        for kind in order:
            if kind not in pending:
                continue
            items = pending[kind] if kind in _LIST_KINDS else [pending[kind]]
            if kind == "move":
                items = _latest_moves(items)
            for value, client in items:
                try:
                    getattr(self, f"_on_{kind}")(value, client)
                except SceneError as exc:
                    self._notify(client, "Not possible", str(exc))
                except (ValueError, TypeError, KeyError, IndexError) as exc:
                    # A browser sent something we refuse: one line, no traceback.
                    log.warning("%s: refused %s=%.80r: %.160s", self.name, kind, value, exc)
                    self._notify(client, "Refused", f"{kind}: {str(exc)[:300]}")
                except Exception as exc:
                    self.errors += 1
                    log.exception("%s: request %s=%r failed", self.name, kind, value)
                    self._notify(client, "Request failed", f"{kind}: {exc}")

    def _tick(self) -> None:
        now = time.monotonic()
        for key, (deadline, client) in list(self._snap_deadline.items()):
            if now >= deadline:
                self._refuse_endpoint(key, client)
        draw_hz, stats_hz = frame_rates()
        if self.playing:
            batch_end = now + 1.0 / draw_hz
            while self.playing and time.monotonic() >= self._next_step:
                try:
                    self._advance()
                except Exception as exc:  # a failing planner pauses this session only
                    self.playing = False
                    self.errors += 1
                    log.exception("%s: stepping failed", self.name)
                    self._notify(None, "Planner error", f"paused: {type(exc).__name__}: {exc}")
                    break
                interval = self._interval()
                t = time.monotonic()
                self._next_step = t if interval == 0.0 else self._next_step + interval
                if self._next_step < t - 0.25:  # fell behind: drop the backlog, keep the pace
                    self._next_step = t
                if t >= batch_end:
                    break
                with self._cond:
                    if self._pending:  # serve requests promptly even at unlimited speed
                        break
        now = time.monotonic()
        if self._dirty and now - self._last_draw >= 1.0 / draw_hz:
            self._draw()
            self._last_draw = now
        if self._stats_dirty and now - self._last_stats >= 1.0 / stats_hz:
            self._draw_stats()
            self._last_stats = now

    def _interval(self) -> float:
        if self.phase == "dijkstra":
            return 1.0 / min(DIJKSTRA_HZ, max(self.speed, 1.0))
        if self.unlimited:
            return 0.0
        return 1.0 / max(self.speed, 1e-3)

    # ------------------------------------------------------------------ model
    def _load(self, scene: Scene) -> None:
        """Adopt a scene: free space, drawing, route (used at start and by the scene picker)."""
        scene, fs = problem_for(scene)
        self.scene = scene
        self.free_space = fs
        self.visibility_edges = None  # built when the layer is first shown (slow on big scenes)
        self.endpoints = {"S": tuple(map(float, scene.start)),
                          "T": tuple(map(float, scene.target))}
        self._snap_deadline.clear()
        self.drawing.build_scene(scene, fs)
        for key, box in self.panels.layers.items():  # build_scene may change defaults
            _assign(box, "value", self.drawing.visible[key])
        for key, gizmo in self.drawing.gizmos.items():
            gizmo.on_update(self._gizmo_cb(key))
        self._replan(animate=self.animate)
        if self.drawing.visible["visibility"]:
            self._show_visibility()

    def _load_named(self, name: str) -> None:
        self._load(problem_for(name)[0])

    def _show_visibility(self) -> None:
        """Draw the scene's visibility graph (computed once per scene, shared by sessions)."""
        if self.visibility_edges is None:
            try:
                vg = visibility_graph(self.scene)
                c = np.asarray(vg.corners, dtype=np.float64).reshape(-1, 2)
                e = np.asarray(vg.edges, dtype=np.int64).reshape(-1, 2)
                self.visibility_edges = c[e] if len(e) else np.zeros((0, 2, 2))
            except Exception:
                log.exception("visibility graph failed")
                self.visibility_edges = np.zeros((0, 2, 2))
        self.drawing.set_visibility_edges(self.visibility_edges)

    def _gizmo_cb(self, key: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            pos = tuple(float(v) for v in np.asarray(event.target.position).ravel()[:2])
            self.request("move", (key, pos, event.phase == "end"), event.client)
        return cb

    def _replan(self, animate: bool) -> None:
        """Plan S -> T again and restart the colony (raises SceneError for a bad S/T)."""
        assert self.free_space is not None
        route = plan_route(self.free_space, self.endpoints["S"], self.endpoints["T"])
        was_reachable = self.route is None or self.route.reachable
        self.route = route
        self.colony = None
        self.snapshot = None
        if animate:
            self.dsteps = list(dijkstra_steps(route.graph))
        else:  # only the final state is drawn: keep one step, not n (each holds n-tuples)
            last = None
            for last in dijkstra_steps(route.graph):  # noqa: B007
                pass
            self.dsteps = [] if last is None else [last]
        self.drawing.set_route(route)
        self._drawn_dj = self._drawn_colony = ()
        if not route.reachable:
            self.phase = "nopath"
            self.dstep_i = len(self.dsteps)
            self.playing = False
            if was_reachable:  # once, not at every drag event
                self._notify(None, "No path", "T cannot be reached from S from here.")
        elif animate:
            self.phase = "dijkstra"
            self.dstep_i = 0
        else:
            self.dstep_i = len(self.dsteps)
            self._start_colony()
        self._dirty = self._stats_dirty = True
        self._next_step = time.monotonic()

    def _start_colony(self) -> None:
        route = self.route
        assert route is not None
        self.colony = Colony(route.start, route.target, route.portals, self.scene.obstacles,
                             self.params)
        self.snapshot = None
        self.phase = "colony"

    def _advance(self) -> None:
        """One unit of progress: a Dijkstra step, or a colony iteration."""
        if self.phase == "dijkstra":
            self.dstep_i = min(self.dstep_i + 1, len(self.dsteps))
            if self.dstep_i >= len(self.dsteps):
                self._start_colony()
        elif self.phase == "colony" and self.colony is not None:
            self.snapshot = self.colony.step()
            self.iterations_done += 1
            self._rate.append(time.monotonic())
            if self.snapshot.done:
                self.phase = "done"
                self.playing = False
        else:
            self.playing = False
        self._dirty = self._stats_dirty = True

    # ------------------------------------------------------------------ requests
    def _on_scene(self, name: Any, client: Any) -> None:
        name = str(name)
        if name not in scene_names():
            raise SceneError(f"unknown scene {name!r}")
        if name == self.scene.name and self.free_space is not None:
            return
        self.playing = False
        try:
            self._load_named(name)
        except SceneError:
            _assign(self.panels.scene, "value", self.scene.name)
            raise
        if client is not None:
            self._on_view("3D", None)

    def _on_reset(self, _value: Any, _client: Any) -> None:
        self.playing = False
        self._replan(animate=self.animate)

    def _on_move(self, value: Any, client: Any) -> None:
        key, pos, final = value
        if key not in ("S", "T"):
            return
        x, y = float(pos[0]), float(pos[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            raise SceneError("position is not a number")
        old = dict(self.endpoints)
        self.endpoints[key] = (x, y)
        try:
            self._replan(animate=False)
        except SceneError:
            self.endpoints = old
            # Keep the last valid route; revert the gizmo now (drag end) or soon.
            self.drawing.mark_endpoint(key, False)
            if final:
                self._refuse_endpoint(key, client)
            else:
                self._snap_deadline[key] = (time.monotonic() + SNAP_BACK_S, client)
            return
        self._snap_deadline.pop(key, None)
        self.drawing.mark_endpoint(key, True)

    def _refuse_endpoint(self, key: str, client: Any) -> None:
        """Tell the browser why, and put the gizmo back at the last valid place."""
        self._snap_deadline.pop(key, None)
        name = "start S" if key == "S" else "target T"
        self._notify(client, f"Invalid {name}",
                     f"{name} must lie in free space inside the field; moved back.")
        self.drawing.set_endpoint(key, self.endpoints[key], valid=True)

    def _on_param(self, value: Any, client: Any) -> None:
        name, raw = value
        p = PARAMS_BY_NAME.get(str(name))
        if p is None:
            raise ValueError(f"unknown parameter {name!r}")
        try:
            v = validate_viewer_value(p, control_value(p, raw))
            new = self.params.replace(**{p.name: v})
        except (ValueError, TypeError, OverflowError) as exc:
            log.warning("%s: refused parameter %s=%.80r: %.160s", self.name, p.name, raw, exc)
            self.panels.show_params(self.params)  # put the control back
            self._notify(client, "Invalid parameter", str(exc)[:300])
            return
        if new == self.params:
            return
        self.params = new
        if client is None:  # not from the control itself (scripts, tests): show it there
            self.panels.show_params(new)
        if self.colony is not None:
            restarted = self.colony.set_params(**{p.name: v})
            if restarted:
                self.snapshot = None
                self.phase = "colony"
        self._dirty = self._stats_dirty = True

    def _on_speed(self, value: Any, client: Any) -> None:
        v = float(value)
        if not math.isfinite(v) or v <= 0:
            raise ValueError("speed must be positive")
        slider = self.panels.speed
        self.speed = min(max(v, float(slider.min)), float(slider.max))
        # Write the control only for a clamped value or a request from elsewhere: writing it on
        # every drag event would race the browser's newer values (viser keeps one value).
        if client is None or self.speed != v:
            _assign(slider, "value", int(round(self.speed)))
        self._next_step = time.monotonic()

    def _on_unlimited(self, value: Any, client: Any) -> None:
        self.unlimited = bool(value)
        if client is None:
            _assign(self.panels.unlimited, "value", self.unlimited)
        self._next_step = time.monotonic()

    def _on_animate(self, value: Any, client: Any) -> None:
        self.animate = bool(value)
        if client is None:
            _assign(self.panels.animate, "value", self.animate)
        if not self.animate and self.phase == "dijkstra":
            self.dstep_i = len(self.dsteps)
            self._start_colony()
            self._dirty = self._stats_dirty = True

    def _on_layer(self, value: Any, client: Any) -> None:
        key, visible = value
        if key in self.drawing.visible:
            if key == "visibility" and visible:
                self._show_visibility()
            self.drawing.set_layer(key, bool(visible))
            if client is None:
                _assign(self.panels.layers[key], "value", bool(visible))

    def _on_play(self, _value: Any, _client: Any) -> None:
        if self.phase in ("done", "nopath"):
            if self.phase == "done":
                self._replan(animate=False)  # play again from a fresh colony
            else:
                return
        self.playing = True
        self._next_step = time.monotonic()
        self._stats_dirty = True

    def _on_pause(self, _value: Any, _client: Any) -> None:
        self.playing = False
        self._stats_dirty = True

    def _on_step(self, _value: Any, client: Any) -> None:
        self.playing = False
        if self.phase in ("dijkstra", "colony"):
            try:
                self._advance()
            except Exception as exc:
                self.errors += 1
                log.exception("%s: stepping failed", self.name)
                self._notify(client, "Planner error", f"{type(exc).__name__}: {exc}")

    def _on_view(self, value: Any, client: Any) -> None:
        targets = [client] if client is not None else self._clients()
        for c in targets:
            set_view(c, self.scene.bounds, str(value), self._view_nudge)
        self._view_nudge += 1

    def _on_export(self, _value: Any, client: Any) -> None:
        data = json.dumps(self.export(), indent=1).encode()
        targets = [client] if client is not None else self._clients()
        for c in targets:
            c.send_file_download(f"antlink-{self.scene.name}.json", data, save_immediately=True)

    # ------------------------------------------------------------------ output
    def _notify(self, client: Any, title: str, body: str) -> None:
        targets = [client] if client is not None else self._clients()
        for c in targets:
            try:
                c.add_notification(title, body, auto_close_seconds=5.0, color="red")
            except Exception:  # the client may just have gone
                log.debug("notification to a closed client dropped", exc_info=True)

    def _draw(self) -> None:
        """Push the current state to the scene nodes (one atomic frame)."""
        route = self.route
        if route is None or self._stopping:
            return
        if self.phase == "dijkstra":
            step = self.dsteps[self.dstep_i - 1] if self.dstep_i > 0 else None
            finished = False
        else:
            step = self.dsteps[-1] if self.dsteps else None
            finished = True
        # Only send what changed: the Dijkstra layers change per step, not per iteration.
        dj_key = (id(route), self.dstep_i, finished)
        colony_key = (id(self.colony), self.snapshot.iteration if self.snapshot else 0)
        with self._atomic():
            if dj_key != self._drawn_dj:
                self.drawing.set_dijkstra(route, step, finished=finished)
                self._drawn_dj = dj_key
            if colony_key != self._drawn_colony:
                if self.snapshot is not None and self.phase != "dijkstra":
                    self._legend = self.drawing.set_snapshot(self.snapshot, route.portals)
                else:
                    self.drawing.clear_colony()
                self._drawn_colony = colony_key
        self._dirty = False
        self.draw_count += 1

    _legend = (0.0, 0.0)
    _drawn_dj: tuple[Any, ...] = ()
    _drawn_colony: tuple[Any, ...] = ()

    def _draw_stats(self) -> None:
        from viewer import colors

        self._stats_dirty = False
        p = self.panels
        snap = self.snapshot
        route = self.route
        it = snap.iteration if snap is not None else 0
        state = "playing" if self.playing else "paused"
        if self.phase == "dijkstra":
            what = f"Dijkstra step {self.dstep_i} / {len(self.dsteps)}"
        elif self.phase == "nopath":
            what = "no path"
        else:
            what = f"colony{' (done)' if self.phase == 'done' else ''}"
        _assign(p.status, "content",
                f"**Iteration** {it} / {self.params.iterations} · {what} · {state}"
                f" · {self.iterations_per_second():.0f} it/s")
        _assign(p.stats, "content", stats_markdown(route, snap, self.params.iterations,
                                                   self.iterations_per_second()))
        _assign(p.legend, "content", colors.heat_legend_html(*self._legend))
        corridor = route.corridor.length if route is not None and route.corridor else math.nan
        data = plot_data(snap, corridor)
        now = time.monotonic()
        due = now - self._last_plot >= 1.0 / PLOT_HZ or not self.playing
        if due and (data[0].shape != self._plot_shape or it != self._plot_it):
            self._last_plot = now
            p.plot.data = data
            self._plot_shape, self._plot_it = data[0].shape, it
            # uPlot's auto range starts at 0 here, squashing the curves: fit y to the data.
            ys = np.concatenate([d[np.isfinite(d)] for d in data[1:]])
            if len(ys):
                lo, hi = float(ys.min()), float(ys.max())
                pad = max(0.02 * (hi - lo), 0.005 * hi, 1e-6)
                step = 10.0 ** math.floor(math.log10(max(hi - lo + 2 * pad, 1e-9)))
                rng = (math.floor((lo - pad) / step) * step, math.ceil((hi + pad) / step) * step)
                if rng != self._plot_range:
                    p.plot.scales = {"x": {"time": False, "auto": True},
                                     "y": {"auto": False, "range": rng}}
                    self._plot_range = rng

    _plot_shape: tuple[int, ...] = ()
    _plot_it = -1
    _plot_range: tuple[float, float] = (0.0, 0.0)
    _last_plot = 0.0

    def export(self) -> dict[str, Any]:
        """The scene, parameters and current result as plain JSON data."""
        route = self.route
        snap = self.snapshot
        scene = self.scene.with_endpoints(self.endpoints["S"], self.endpoints["T"])
        fs = self.free_space
        out: dict[str, Any] = {
            "format": "antlink-result/1",
            "scene": scene.to_dict(),
            "links": [] if fs is None else np.asarray(fs.links).tolist(),
            "params": self.params.to_dict(),
            "phase": self.phase,
        }
        if route is not None:
            out["dijkstra"] = {
                "reachable": bool(route.dijkstra.reachable),
                "length": _num(route.dijkstra.length),
                "nodes": list(route.dijkstra.names),
                "path": np.asarray(route.dijkstra.path).tolist(),
            }
            out["link_ids"] = [int(i) + 1 for i in route.link_ids]
            for key, opt in (("corridor_optimum", route.corridor),
                             ("global_optimum", route.global_opt)):
                out[key] = None if opt is None else {
                    "length": _num(opt.length), "path": np.asarray(opt.path).tolist()}
        if snap is not None:
            out["colony"] = {
                "iteration": int(snap.iteration),
                "best_length": _num(snap.best_length),
                "best_iteration": int(snap.best_iteration),
                "best_lambdas": np.asarray(snap.best_lambdas).tolist(),
                "best_path": np.asarray(snap.best_path).tolist(),
                "history": np.asarray(snap.history).tolist(),
                "iter_best_history": np.asarray(snap.iter_best_history).tolist(),
            }
        return out


PLOT_POINTS = 300
"""The convergence plot is binned to at most this many points: it is re-sent whole."""
PLOT_HZ = 3.0
"""Convergence plot updates per second while playing (each re-sends the whole plot)."""


def plot_data(snap: ColonySnapshot | None, corridor: float) -> tuple[np.ndarray, ...]:
    """(iteration, best so far, iteration best, corridor optimum) arrays for the plot.

    Long runs are binned to ``PLOT_POINTS`` points (best so far at each bin's end, the lowest
    iteration best inside it) so a 100 000 iteration run costs what a 400 iteration one does.
    """
    it = snap.iteration if snap is not None else 0
    if snap is None or it <= 0:
        nan = np.full(1, np.nan, dtype=np.float32)
        return (np.zeros(1, dtype=np.float32), nan, nan, nan)
    best = np.asarray(snap.history, dtype=np.float64)[:it]
    ib = np.asarray(snap.iter_best_history, dtype=np.float64)[:it]
    x = np.arange(1, it + 1, dtype=np.float64)
    if it > PLOT_POINTS:
        starts = np.linspace(0, it, PLOT_POINTS + 1).astype(np.int64)[:-1]
        ends = np.r_[starts[1:], it]
        x, best, ib = x[ends - 1], best[ends - 1], np.minimum.reduceat(ib, starts)
    corr = np.full(len(x), corridor)
    return tuple(a.astype(np.float32) for a in (x, best, ib, corr))


def _assign(handle: Any, prop: str, value: Any) -> None:
    """Set a GUI prop only when it changes (every assignment is a message to the browser)."""
    if getattr(handle, prop) != value:
        setattr(handle, prop, value)


def _num(v: Any) -> float | None:
    f = float(v)
    return f if math.isfinite(f) else None


def _latest_moves(items: list[tuple[Any, Any]]) -> list[tuple[Any, Any]]:
    """Coalesce gizmo moves: only the latest position of each endpoint is planned.

    A drag end arrives last and carries the final position, so keeping the latest item also
    keeps the end flag.
    """
    latest: dict[str, tuple[Any, Any]] = {}
    for value, client in items:
        latest[str(value[0])] = (value, client)
    return list(latest.values())


def stats_markdown(route: Route | None, snap: ColonySnapshot | None,
                   budget: int | None = None, rate: float | None = None) -> str:
    """The stats table: Dijkstra, best, improvement, both optima, the gap to the corridor,
    the iteration (of the budget ``budget``) and the iterations per second ``rate``."""
    if route is None:
        return ""
    dj = route.dijkstra.length if route.dijkstra.reachable else math.inf
    rows = [("Dijkstra (initial), m", _fmt(dj))]
    if snap is not None:
        imp = 100.0 * (dj - snap.best_length) / dj if math.isfinite(dj) and dj > 0 else math.nan
        rows.append((f"best (iteration {snap.best_iteration}), m",
                     f"{_fmt(snap.best_length)} ({_fmt(imp, 1)} % shorter)"))
    else:
        rows.append(("best", "–"))
    if route.corridor is not None:
        c = route.corridor.length
        gap = (f" · gap {_fmt(100.0 * (snap.best_length - c) / c, 2)} %"
               if snap is not None and c > 0 else "")
        rows.append(("corridor optimum, m", f"{_fmt(c)}{gap}"))
    if route.global_opt is not None:
        rows.append(("global optimum, m", _fmt(route.global_opt.length)))
    ids = [f"l{i + 1}" for i in route.link_ids]
    shown = " ".join(ids[:12]) + (f" … ({len(ids)} in all)" if len(ids) > 12 else "")
    rows.append(("links crossed", shown or "–"))
    it = snap.iteration if snap is not None else 0
    rows.append(("iteration", f"{it}" + (f" / {budget}" if budget else "")))
    if rate is not None:
        rows.append(("iterations/s", f"{rate:.0f}"))
    body = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return "| | value |\n|---|---|\n" + body


def _fmt(v: float, digits: int = 4) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "–"


def set_view(client: Any, bounds: tuple[float, float, float, float], mode: str,
             nudge: int = 0) -> None:
    """Move a client's camera to the 3D preset or to the top-down "2D" plan view.

    viser has no orthographic camera: the plan view is a 10 degree field of view from far
    above, which is nearly undistorted. The near plane moves out with it, or the depth
    buffer could no longer separate the flat layers. Each preset is nudged by a different
    tiny amount every time, because viser skips camera writes close to its (one echo late)
    cached pose, which would make a quick 3D -> 2D -> 3D toggle do nothing.
    """
    pos, look, fov, near, far = camera_preset(bounds, mode, nudge)
    cam = client.camera
    cam.fov = fov
    cam.near = near
    cam.far = far
    cam.up_direction = (0.0, 0.0, 1.0)
    cam.position = pos
    cam.look_at = look


def camera_preset(bounds: tuple[float, float, float, float], mode: str, nudge: int = 0
                  ) -> tuple[tuple[float, float, float], tuple[float, float, float],
                             float, float, float]:
    """(position, look_at, fov, near, far) of the "3D" or "2D" preset for a field."""
    xmin, ymin, xmax, ymax = bounds
    extent = max(xmax - xmin, ymax - ymin, 1e-9)
    # Aim a little right of the field's centre: the control panel covers the right side.
    cx, cy = (xmin + xmax) / 2.0 + PANEL_SHIFT * extent, (ymin + ymax) / 2.0
    stretch = 1.0 + 1e-4 * (nudge % 7 + 1)  # nudge along the view ray: no roll, no tilt
    if mode == "2D":
        fov = math.radians(10.0)
        dist = 0.62 * extent / math.tan(fov / 2.0) * stretch
        pos = (cx, cy - dist * 1e-3, dist)
        return pos, (cx, cy, 0.0), fov, dist * 0.5, dist * 2.0
    fov = math.radians(50.0)
    look = (cx, cy + 0.05 * extent, 0.0)
    pos = (cx, look[1] - 1.35 * extent * stretch, 1.05 * extent * stretch)
    return pos, look, fov, extent * 0.005, extent * 20.0


PANEL_SHIFT = 0.16
"""Horizontal offset of the camera target, in field extents (room for the GUI panel)."""


__all__ = ["Session", "set_view", "camera_preset", "stats_markdown", "scene_names", "lift"]
