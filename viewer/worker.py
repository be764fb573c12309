"""A session's one worker thread: take the pending requests, serve them, advance, draw.

The worker is the only thing that touches the session's run and the only writer of its handles
(viser does not lock concurrent writes to one handle). Each round it takes every pending
request from the :class:`~viewer.requests.RequestQueue` (coalesced, in serving order), serves
them through :mod:`viewer.dispatch`, puts back S/T positions whose refusal is due, advances
the run while steps are due at the chosen pace (:class:`~viewer.pacing.Pacer`, at most one
frame period per round) and lets the :class:`~viewer.render.Renderer` draw what the frame
budget allows. It sleeps on the queue's condition until the next thing is due, forever when
paused and drawn: an idle session costs no CPU.

Nothing a browser sends may kill it: every request is served inside ``try`` (a refusal is a
notification), and a failing planner pauses this session only.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING

from planner.runs.run import Phase
from viewer import handlers
from viewer.pacing import frame_rates, step_interval

if TYPE_CHECKING:
    from viewer.session import Session

log = logging.getLogger("antlink.viewer")

WALK_MAX_SPEED = 4.0
"""At this speed (iterations/s) or slower the ants walk their tours within each iteration."""
WALK_SHARE = 0.75
"""Share of an iteration's interval the walk takes; the rest shows the arrival and deposit."""


class Worker:
    """The thread serving one session (started by :meth:`Session.start`)."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self.thread = threading.Thread(target=self._run, name=f"antlink-{session.name}",
                                       daemon=True)
        self.busy = False  # serving a batch (wait_idle waits for it)

    def start(self) -> None:
        """Start the thread (it runs until the session's queue closes)."""
        self.thread.start()

    def _run(self) -> None:
        try:
            self._loop()
        finally:  # a closed tab's colony can be tens of MB: drop it now
            self.session.release_run()

    def _loop(self) -> None:
        session = self.session
        queue = session.queue
        while True:
            with queue.cond:
                if queue.closed:
                    return
                if not queue.has_pending():
                    timeout = self.timeout()
                    if timeout is None or timeout > 0:
                        queue.cond.wait(timeout)
                if queue.closed:  # close() may have run while we waited (mypy cannot know)
                    return  # type: ignore[unreachable]
                batch = queue.take()
                self.busy = True
            try:
                for kind, value, client in batch:
                    session.serve(kind, value, client)
                self.tick()
            except Exception:  # never let the worker die; the session keeps serving
                session.count_error()
                log.exception("%s: worker error", session.name)
                time.sleep(0.05)
            finally:
                self.busy = False

    def timeout(self) -> float | None:
        """Seconds until the next step, redraw or snap-back is due (None: nothing is)."""
        session = self.session
        view = session.view_state
        now = time.monotonic()
        waits: list[float] = []
        if view.playing:
            waits.append(session.pacer.wait())
        waits.extend(session.renderer.waits(now, *frame_rates()))
        for deadline, _ in view.snap_backs.values():
            waits.append(deadline - now)
        if not waits:
            return None
        return max(0.0, min(waits))

    def tick(self) -> None:
        """After serving a batch: put back the S/T whose refusal is due, play, draw."""
        session = self.session
        now = time.monotonic()
        for key, (deadline, client) in list(session.view_state.snap_backs.items()):
            if now >= deadline:
                handlers.refuse_endpoint(session, key, client)
        draw_hz, stats_hz = frame_rates()
        if session.view_state.playing:
            self.play(now + 1.0 / draw_hz)
        session.renderer.tick(draw_hz, stats_hz)

    def play(self, batch_end: float) -> None:
        """Advance while steps are due, up to one frame period (then draw)."""
        session = self.session
        view = session.view_state
        run = session.run
        while view.playing and run is not None and session.pacer.due():
            before = run.iteration
            try:
                handlers.advance(session)
            except Exception as exc:  # a failing planner pauses this session only
                view.playing = False
                session.count_error()
                log.exception("%s: stepping failed", session.name)
                session.notify(None, "Planner error", f"paused: {type(exc).__name__}: {exc}")
                return
            interval = step_interval(run.phase is Phase.DIJKSTRA, view.speed, view.unlimited)
            session.pacer.stepped(interval)
            if (run.iteration > before and not view.unlimited and view.speed <= WALK_MAX_SPEED
                    and run.snapshot is not None):
                view.walk = (time.monotonic(), WALK_SHARE * interval, run.snapshot)
            if time.monotonic() >= batch_end or session.queue.has_pending():
                return  # draw now; serve requests promptly even at unlimited speed
