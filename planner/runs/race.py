"""Who wins a race of two colonies, and where each one's gap to the optimum comes from.

The gap of a colony's best path to the corridor optimum (the shortest path through the same
link lines) has two parts:

* the **grid gap**: grid optimum - corridor optimum, what restricting each lambda to the
  colony's grid costs (no search could do better on that grid);
* the **search gap**: best - grid optimum, what the colony has not found (yet) on its grid.

So a race tells apart "B's grid is finer" from "B searches better". The colonies never see
these optima; they are yardsticks for the people watching.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["LaneResult", "RaceSummary", "race_summary", "TIE_TOLERANCE"]

TIE_TOLERANCE = 1e-9
"""Relative difference of the best lengths below which a race is a tie."""


@dataclass(frozen=True)
class LaneResult:
    """One colony of a race: its best so far and the decomposition of its gap (metres)."""

    best: float
    best_iteration: int
    grid_gap: float
    search_gap: float

    @property
    def gap(self) -> float:
        """best - corridor optimum = grid gap + search gap."""
        return self.grid_gap + self.search_gap


@dataclass(frozen=True)
class RaceSummary:
    """``winner`` is "A", "B" or "tie"; ``margin`` how much shorter the winner's best is."""

    a: LaneResult
    b: LaneResult
    winner: str
    margin: float
    margin_pct: float


def _lane(best: float, best_iteration: int, grid_opt: float, corridor: float) -> LaneResult:
    return LaneResult(float(best), int(best_iteration), float(grid_opt - corridor),
                      float(best - grid_opt))


def race_summary(best_a: float, it_a: int, best_b: float, it_b: int, *, corridor: float,
                 grid_a: float, grid_b: float) -> RaceSummary:
    """Winner, margin and the gap decomposition of colonies A and B (NaN optima give NaN
    gaps; the winner needs only the best lengths)."""
    a = _lane(best_a, it_a, grid_a, corridor)
    b = _lane(best_b, it_b, grid_b, corridor)
    if not (math.isfinite(best_a) and math.isfinite(best_b)):
        return RaceSummary(a, b, "tie", math.nan, math.nan)
    diff = best_a - best_b
    if abs(diff) <= TIE_TOLERANCE * max(abs(best_a), abs(best_b), 1e-300):
        return RaceSummary(a, b, "tie", 0.0, 0.0)
    loser = max(best_a, best_b)
    return RaceSummary(a, b, "B" if diff > 0 else "A", abs(diff),
                       100.0 * abs(diff) / loser if loser > 0 else math.nan)
