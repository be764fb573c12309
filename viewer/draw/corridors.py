"""The competing corridors of a K > 1 run (issue 11): drawn and labelled, the winner marked.

With ``corridors`` K > 1 the run's colonies race on K distinct corridors (planner/corridors).
Each corridor is drawn as its colony's best path so far (before its first iteration: the
corridor's link midpoints), in its own colour, with a label ``#k length  tau`` (the best length
and the mean pheromone on the edges of that best tour); eliminated corridors turn dashed and
pale, and the leader (the winner at the end) is drawn thick in gold. So a class sees the
paper's corridor (#0) lose to one around an obstacle on the other side.

Nodes are made once per scene (K at most the declared maximum) and afterwards only assigned,
like every other layer (viewer/draw/drawing.py); the :class:`CorridorsView` is owned by the
Drawing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planner.colony.params import PARAMS_BY_NAME
from viewer.draw import colors
from viewer.draw.layers import Visibility, node_name
from viewer.draw.nodes import NodeGroup
from viewer.draw.primitives import dash_segments, lift, polyline_segments

LAYER = "corridors"
_K_HI = PARAMS_BY_NAME["corridors"].hi
assert _K_HI is not None  # K is declared with a range: its top is how many nodes are made
MAX_K = int(_K_HI)
WINNER: colors.Rgb = (240, 180, 0)
PALETTE: tuple[colors.Rgb, ...] = (
    (30, 90, 230), (200, 40, 160), (0, 150, 140), (150, 90, 30), (110, 60, 200),
    (0, 120, 60), (210, 70, 70), (90, 110, 130),
)
"""Corridor colours (#0, the Dijkstra corridor, in the initial path's blue)."""


def _pale(rgb: colors.Rgb) -> colors.Rgb:
    return tuple(int(c + 0.35 * (235 - c)) for c in rgb)  # type: ignore[return-value]


def best_tour_pheromone(snap: Any) -> float:
    """Mean pheromone on the edges of ``snap``'s best-so-far tour (NaN if it is off-grid)."""
    tau = np.asarray(snap.pheromone)
    grid = np.asarray(snap.grid_values)
    best = np.asarray(snap.best_lambdas)
    n = len(best)
    if n == 0:
        return float(tau[0, 0, 0])
    if not np.all(np.isfinite(best)):
        return math.nan
    idx = np.abs(grid - best[:, None]).argmin(axis=1)
    rows = np.concatenate([[0], idx])
    cols = np.concatenate([idx, [0]])
    return float(tau[np.arange(n + 1), rows, cols].mean())


def label_anchor(path: np.ndarray, k: int, count: int) -> np.ndarray:
    """Where corridor ``k`` of ``count`` is labelled: at fraction (k + 1) / (count + 1) of its
    length, so the labels of corridors that run side by side do not pile up."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    seg = np.hypot(*np.diff(path, axis=0).T)
    total = float(seg.sum())
    if len(path) < 2 or total <= 0.0:
        return path[0]
    at = total * (k + 1) / (count + 1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = int(np.clip(np.searchsorted(cum, at) - 1, 0, len(seg) - 1))
    f = (at - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    return path[i] + f * (path[i + 1] - path[i])


def corridor_label(k: int, snap: Any, alive: bool, leader: bool, done: bool) -> str:
    """``#k 261.38  τ 0.42``, with the winner / eliminated mark."""
    if snap is None:
        return f"#{k}"
    text = f"#{k} {snap.best_length:.2f}  τ {best_tour_pheromone(snap):.3g}"
    if leader:
        text += "  ★ winner" if done else "  ★"
    elif not alive:
        text += "  (out)"
    return text


class CorridorsView:
    """The corridors layer of a drawing: ``corridors/0 ..`` (the K best paths and their
    labels) and ``corridors/winner`` under ``/antlink`` of ``api``, made at the first K > 1
    iteration of a scene."""

    def __init__(self, api: Any, visibility: Visibility) -> None:
        self.visibility = visibility
        self.group = NodeGroup(api, visibility)
        self.unit = 1.0
        self.wall = 0.0

    def build(self, unit: float, wall: float) -> None:
        """A new scene (its nodes already removed with the whole tree)."""
        self.group.forget()
        self.unit, self.wall = unit, wall

    def _made(self) -> bool:
        return f"{LAYER}/winner" in self.group

    def _ensure(self) -> None:
        if self._made():
            return
        group, u = self.group, self.unit
        for k in range(MAX_K):
            group.segments(LAYER, f"{LAYER}/{k}", np.zeros((0, 2, 2)),
                           PALETTE[k % len(PALETTE)], 1.25 * u, 2.5)
            group.add(LAYER, f"{LAYER}/{k}/label", group.api.add_label(
                node_name(f"{LAYER}/{k}/label"), "", position=(0.0, 0.0, 0.0),
                anchor="bottom-center", font_screen_scale=0.8))
            group[f"{LAYER}/{k}/label"].visible = False
        group.segments(LAYER, f"{LAYER}/winner", np.zeros((0, 2, 2)), WINNER, 1.3 * u, 6.0)

    def update(self, state: Any) -> None:
        """Draw ``state.corridors`` (a run with K > 1), or clear the layer."""
        search = getattr(state, "corridors", None)
        if search is None or state.route is None:
            self.clear()
        else:
            self.show(search, state.route.start, state.route.target)

    def clear(self) -> None:
        """No corridors (K = 1, a new route, or no path)."""
        if not self._made():
            return  # never drawn in this scene: nothing to clear
        for k in range(MAX_K):
            self._hide(k)
        self.group.set_segments(f"{LAYER}/winner", np.zeros((0, 2, 2)), WINNER, 1.3 * self.unit)

    def _hide(self, k: int) -> None:
        group = self.group
        key = f"{LAYER}/{k}"
        if len(group[key].points):
            group.set_segments(key, np.zeros((0, 2, 2)), PALETTE[k % len(PALETTE)],
                               1.25 * self.unit)
        group[f"{key}/label"].visible = False

    def show(self, search: Any, start: Any, target: Any) -> None:
        """Draw a :class:`~planner.colony.corridor_search.CorridorSnapshot`."""
        self._ensure()
        group, u = self.group, self.unit
        shown = self.visibility.layers.get(LAYER, True)
        for k in range(MAX_K):
            if k >= len(search.corridors):
                self._hide(k)
                continue
            corridor = search.corridors[k]
            snap = search.snapshots[k]
            if snap is not None:
                path = np.asarray(snap.best_path)
            else:
                mids = np.asarray(corridor.portals).mean(axis=1).reshape(-1, 2)
                path = np.vstack([start, mids, target])
            segs = polyline_segments(path)
            alive = search.alive[k]
            rgb = PALETTE[k % len(PALETTE)]
            if not alive:
                segs = dash_segments(segs, 2.0 * u, 1.5 * u)
                rgb = _pale(rgb)
            # lifted apart by rank so overlapping corridors do not z-fight
            group.set_segments(f"{LAYER}/{k}", segs, rgb, (1.25 + 0.01 * k) * u)
            label = group[f"{LAYER}/{k}/label"]
            label.text = corridor_label(k, snap, alive, k == search.leader, search.done)
            label.position = tuple(float(v) for v in lift(
                label_anchor(path, k, len(search.corridors)), self.wall + 1.5 * u))
            label.visible = shown
        best = search.snapshots[search.leader]
        winner = polyline_segments(best.best_path) if best is not None else np.zeros((0, 2, 2))
        group.set_segments(f"{LAYER}/winner", winner, WINNER, 1.3 * u)


def status_suffix(state: Any) -> str:
    """`` · 4 corridors, #1 leads`` for the status line (empty with K = 1)."""
    search = getattr(state, "corridors", None)
    if search is None:
        return ""
    verb = "won" if search.done else "leads"
    return f" · {len(search.corridors)} corridors, #{search.leader} {verb}"


def stats_rows(state: Any) -> list[tuple[str, str]]:
    """Stats rows of a K > 1 run: the best over the corridors and which corridor has it."""
    search = getattr(state, "corridors", None)
    if search is None or search.best is None:
        return []
    alive = sum(search.alive)
    return [(f"best of {len(search.corridors)} corridors (#{search.leader}), m",
             f"{search.best_length:.4f} ({alive} still running)" if not search.done
             else f"{search.best_length:.4f}"),
            ("colony A", "the Dijkstra corridor's (#0); the others are drawn on the field")]
