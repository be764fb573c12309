"""A bounded record of a colony's past iterations, for a replay timeline.

A :class:`~planner.colony.colony.ColonySnapshot` is too heavy to keep per iteration: it copies the
whole history (O(iteration)) and the pheromone, ``(n + 1) x G x G`` floats (0.7 MB at G = 101). A
:class:`ReplayFrame` keeps what a replay shows: every ant's tour and length, the best so far, and
the pheromone *arriving* at each candidate point (``n x G``), in float32. The curves need no frames:
they are prefixes of the latest snapshot's histories.

:class:`History` keeps frames under ``max_bytes``: when full it thins the older half (every
other frame), so recent iterations stay dense and the whole run stays reachable, ever more
coarsely. What is kept: at most ``max_bytes`` of frames (default 24 MB), always the first and
the latest iteration (beyond three frames).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.colony.snapshot import ColonySnapshot

__all__ = ["ReplayFrame", "History", "incoming_pheromone", "DEFAULT_MAX_BYTES"]

DEFAULT_MAX_BYTES = 24 * 1024 * 1024


def incoming_pheromone(pheromone: np.ndarray, n: int, g: int) -> np.ndarray:
    """``(n, G)``: the largest pheromone on the edges entering each candidate point.

    It is what an ant one layer before sees. Block 0 of the colony's pheromone is ``G x G``
    but only its row 0 (S) is used (``planner/colony/colony.py``).
    """
    out = np.zeros((n, g), dtype=np.float64)
    pher = np.asarray(pheromone, dtype=np.float64)
    if n == 0 or pher.ndim != 3 or pher.shape[0] < n:
        return out
    k = min(g, pher.shape[2])
    out[0, :k] = pher[0, 0, :k]
    if n > 1:
        out[1:, :k] = pher[1:n, :, :k].max(axis=1)
    return out


@dataclass(frozen=True)
class ReplayFrame:
    """One past iteration, slim (float32): what a replay draws."""

    iteration: int
    tours: np.ndarray
    lengths: np.ndarray
    best_path: np.ndarray
    best_length: float
    best_iteration: int
    grid_values: np.ndarray
    heat_values: np.ndarray

    @classmethod
    def of(cls, snap: ColonySnapshot) -> ReplayFrame:
        grid = np.asarray(snap.grid_values)
        n, g = (grid.shape if grid.ndim == 2 else (0, 0))
        return cls(int(snap.iteration), np.asarray(snap.tours, np.float32),
                   np.asarray(snap.lengths, np.float32), np.asarray(snap.best_path, np.float32),
                   float(snap.best_length), int(snap.best_iteration), grid.astype(np.float32),
                   incoming_pheromone(snap.pheromone, n, g).astype(np.float32))

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.tours, self.lengths, self.best_path,
                                      self.grid_values, self.heat_values)) + 200


class History:
    """Frames of one colony run under a byte budget (older ones thinned, never all lost)."""

    def __init__(self, max_bytes: int = DEFAULT_MAX_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self._frames: list[ReplayFrame] = []
        self.nbytes = 0

    def __len__(self) -> int:
        return len(self._frames)

    def clear(self) -> None:
        """Forget every frame (a new colony)."""
        self._frames = []
        self.nbytes = 0

    def record(self, snap: ColonySnapshot) -> None:
        """Keep a slim frame of ``snap`` (iterations must increase; a repeat is ignored)."""
        if self._frames and snap.iteration <= self._frames[-1].iteration:
            return
        frame = ReplayFrame.of(snap)
        self._frames.append(frame)
        self.nbytes += frame.nbytes
        while self.nbytes > self.max_bytes and self._thin():
            pass

    def _thin(self) -> bool:
        """Drop every other frame of the older half (its first, the run's first, stays);
        False when there is nothing left to drop (three frames or fewer)."""
        half = len(self._frames) // 2
        if half < 2:
            return False
        old, new = self._frames[:half], self._frames[half:]
        self._frames = old[::2] + new
        self.nbytes = sum(f.nbytes for f in self._frames)
        return True

    def span(self) -> tuple[int, int]:
        """(first, latest) iteration kept; (0, 0) when empty."""
        if not self._frames:
            return (0, 0)
        return (self._frames[0].iteration, self._frames[-1].iteration)

    def frame(self, iteration: int) -> ReplayFrame | None:
        """The kept frame nearest to ``iteration`` at or before it (the first if before)."""
        if not self._frames:
            return None
        its = np.fromiter((f.iteration for f in self._frames), dtype=np.int64,
                          count=len(self._frames))
        i = int(np.searchsorted(its, iteration, side="right")) - 1
        return self._frames[max(i, 0)]
