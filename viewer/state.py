"""The view state of one session: how the run is shown and paced, in one object.

The run itself (:class:`planner.runs.run.Run`) is the model; this is what the viewer adds on
top of it: the speed, whether it plays, the Dijkstra animation, what is revealed, which colony
the controls edit, the replayed iteration, the lesson, the inspected link, click-to-place, the
ants' walk and the S/T positions waiting to snap back. The session owns one :class:`ViewState`;
the handlers change it, the worker and the renderer read it. Only the session's worker writes
it (the callbacks that read ``placing`` from viser's threads read one attribute).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from viewer.pacing import PLAYING, Playing

DEFAULT_SPEED = 20
"""Colony iterations per second of a new session."""


@dataclass
class ViewState:
    """How one session shows its run (see the module docstring)."""

    speed: float = float(DEFAULT_SPEED)
    """Colony iterations per second (the speed slider's value, clamped to its range)."""
    unlimited: bool = False
    """Step as fast as the machine allows (batches of one frame period)."""
    animate: bool = True
    """Animate the Dijkstra search (off: a new route goes straight to the colony)."""
    revealed: bool = False
    """The exact optima are shown (ghosts, plot lines, table rows)."""
    lane: str = "A"
    """The colony the parameter controls edit (B only in a race)."""
    cursor: int | None = None
    """The replayed iteration (None: live)."""
    lesson: tuple[Any, int] | None = None
    """(Lesson, figure index) while a lesson runs."""
    inspecting: str | None = None
    """V name of the link the probability inspector shows."""
    placing: str | None = None
    """"S"/"T" while click-to-place is armed."""
    walk: tuple[float, float, Any] | None = None
    """The ants walking their tours within an iteration: (start, duration, snapshot)."""
    camera_nudge: int = 0
    """How many camera presets were sent (each is nudged a little: viser skips a pose close to
    the one it last cached)."""
    snap_backs: dict[str, tuple[float, Any]] = field(default_factory=dict)
    """S/T positions refused during a drag: when each goes back, and the browser to tell."""
    budget: Playing = field(default=PLAYING, repr=False, compare=False)
    """The process-wide set of playing sessions the frame budget is shared by."""
    _playing: bool = field(default=False, repr=False)

    @property
    def playing(self) -> bool:
        """True while the session advances on its own (and counts in the frame budget)."""
        return self._playing

    @playing.setter
    def playing(self, value: bool) -> None:
        self._playing = bool(value)
        self.budget.set(id(self), self._playing)

    def leave_budget(self) -> None:
        """The session closes: it no longer shares the frame budget."""
        self.budget.set(id(self), False)
