"""How fast a session steps and draws: the process-wide frame budget and a step pacer.

A frame costs about 2 ms of Python and a paper-scene iteration about 0.6 ms: with ten sessions
playing, 30 frames per second each would leave no CPU for the colonies. So the per-session
frame rates shrink as more sessions play, down to floors, and the worker sleeps when there is
nothing to do (an idle server costs ~0 CPU).
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable

DRAW_HZ = 30.0
"""Upper bound on redraws per second of one session (viser sends in ~1/60 s windows anyway)."""
STATS_HZ = 8.0
"""Upper bound on stats updates per second (text re-layouts are costlier)."""
PLOT_HZ = 3.0
"""Convergence plot updates per second while playing (each re-sends the whole plot)."""
TOTAL_DRAW_HZ = 150.0
TOTAL_STATS_HZ = 40.0
MIN_DRAW_HZ = 10.0
MIN_STATS_HZ = 2.0
"""Frame budgets shared by all playing sessions of the process, and the per-session floors."""
DIJKSTRA_HZ = 6.0
"""Dijkstra animation speed cap (steps per second): slow enough to follow N -> M."""
BACKLOG_S = 0.25
"""A session that fell further behind than this drops the backlog and keeps the pace."""


class Playing:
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


PLAYING = Playing()


def frame_rates(playing: int | None = None) -> tuple[float, float]:
    """(draws per second, stats updates per second) each playing session may use now."""
    n = max(1, PLAYING.count() if playing is None else playing)
    return (max(MIN_DRAW_HZ, min(DRAW_HZ, TOTAL_DRAW_HZ / n)),
            max(MIN_STATS_HZ, min(STATS_HZ, TOTAL_STATS_HZ / n)))


class Pacer:
    """When the next step is due, at a given interval, dropping a backlog."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.next = clock()

    def due(self) -> bool:
        return self.clock() >= self.next

    def wait(self) -> float:
        """Seconds until the next step (<= 0: due)."""
        return self.next - self.clock()

    def stepped(self, interval: float) -> None:
        """Record a step; ``interval`` 0 means as fast as possible."""
        t = self.clock()
        self.next = t if interval == 0.0 else self.next + interval
        if self.next < t - BACKLOG_S:
            self.next = t

    def now(self) -> None:
        """Make the next step due at once (Play, a speed change)."""
        self.next = self.clock()


class StepRate:
    """Colony iterations per second over the last second (the status line's rate)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic, keep: int = 400) -> None:
        self.clock = clock
        self._times: collections.deque[float] = collections.deque(maxlen=keep)

    def stepped(self) -> None:
        """Record one colony iteration now."""
        self._times.append(self.clock())

    def per_second(self) -> float:
        """How many were recorded within the last second."""
        now = self.clock()
        return float(sum(1 for t in list(self._times) if now - t <= 1.0))


def step_interval(searching: bool, speed: float, unlimited: bool) -> float:
    """Seconds between steps: Dijkstra at most DIJKSTRA_HZ, the colony at ``speed``."""
    if searching:
        return 1.0 / min(DIJKSTRA_HZ, max(speed, 1.0))
    if unlimited:
        return 0.0
    return 1.0 / max(speed, 1e-3)
