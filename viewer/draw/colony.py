"""A colony's layer, one per race lane: its ant tours and best path, and for lane A the
pheromone (points and bars) and the ants walking at slow speeds.

Like viser's ``ViserUrdf``, a :class:`ColonyLayer` is given the scene API, makes its nodes
under ``/antlink`` when it is made, keeps their handles, updates them in place
(:meth:`ColonyLayer.show`) and removes them (:meth:`ColonyLayer.remove`). The drawing makes
lane A's with the scene and lane B's when a race draws its first iteration; lane B's nodes go
when the race does. The lanes' styles keep the node names the browser and the tests know
(``ants``, ``best``; ``ants_b``, ``best_b``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from viewer.draw import colors
from viewer.draw.layers import BAR_HEIGHT, Visibility, node_name
from viewer.draw.nodes import NodeGroup
from viewer.draw.primitives import (
    lift,
    pheromone_bars,
    pheromone_points,
    polyline_segments,
    set_cloud,
    tour_segments,
    walked_segments,
)


@dataclass(frozen=True)
class LaneStyle:
    """How one lane is drawn: its node names, colours and heights."""

    suffix: str
    """Appended to the node names (``ants`` + suffix)."""
    short: colors.Rgb
    """The colour of the iteration's shortest tour."""
    long: colors.Rgb
    """The colour of its longest tour (and of an empty tours node)."""
    best: colors.Rgb
    ants_z: float
    best_z: float
    """Heights of the tours and the best path in field units (B's a little above A's, so
    they never z-fight)."""
    pheromone: bool
    """Whether the lane draws its pheromone and walking ants (lane A: one colour bar)."""


LANES: dict[str, LaneStyle] = {
    "A": LaneStyle("", colors.ANT_SHORT, colors.ANT_LONG, colors.BEST_PATH, 0.9, 1.4, True),
    # Colony B of a race: its tours and best path in cool colours, beside A's warm ones.
    "B": LaneStyle("_b", colors.RACE_B, colors.RACE_B_ITER, colors.RACE_B, 0.95, 1.45,
                   False),
}


class ColonyLayer:
    """The nodes of one colony lane under ``/antlink`` of ``api`` (layers "ants",
    "pheromone", "best"), made empty; ``unit`` is the field's drawing unit (1/200 of its
    extent) and ``marker`` the marker scale (<= 1 on dense scenes)."""

    def __init__(self, api: Any, visibility: Visibility, style: LaneStyle, unit: float,
                 marker: float) -> None:
        self.style = style
        self.unit = unit
        self.group = group = NodeGroup(api, visibility)
        self.ants, self.best = "ants" + style.suffix, "best" + style.suffix
        self.ants_z, self.best_z = style.ants_z * unit, style.best_z * unit
        empty = np.zeros((0, 2, 2))
        group.segments("ants", self.ants, empty, style.long, self.ants_z, 1.0)
        if style.pheromone:
            group.cloud("pheromone", "pheromone", colors.ANT_SHORT, 1.6 * (marker * unit))
            group.cloud("ants", "ant_heads", colors.ANT_SHORT, 2.4 * (marker * unit))
            # Pheromone bars: one vertical segment per candidate point, as tall as its
            # pheromone (the third dimension put to use; from above, the 2D view, they are
            # the dots' colours).
            group.add("pheromone", "pheromone/bars", api.add_line_segments(
                node_name("pheromone_bars"), np.zeros((0, 2, 3), np.float32),
                np.zeros((0, 2, 3), np.uint8), thickness=4.0, thickness_units="screen"))
        group.segments("best", self.best, empty, style.best, self.best_z, 4.0)

    def set_marker(self, marker: float) -> None:
        """The markers' sizes follow the links' median length (an edit changed it)."""
        if self.style.pheromone:
            self.group["pheromone"].point_size = 1.6 * marker * self.unit
            self.group["ant_heads"].point_size = 2.4 * marker * self.unit

    def clear(self) -> None:
        """No tours, no best path, no pheromone (new route, reset, or no path)."""
        empty = np.zeros((0, 2, 2))
        self.group.set_segments(self.ants, empty, self.style.long, self.ants_z)
        self.group.set_segments(self.best, empty, self.style.best, self.best_z)
        if self.style.pheromone:
            set_cloud(self.group["pheromone"], np.zeros((0, 3), np.float32),
                      np.zeros((0, 3), np.uint8))
            bars = self.group["pheromone/bars"]
            bars.points = np.zeros((0, 2, 3), np.float32)
            bars.colors = np.zeros((0, 2, 3), np.uint8)

    def show(self, snap: Any, portals: np.ndarray) -> tuple[float, float]:
        """Draw one iteration; returns the pheromone (min, max) for the colour bar (NaN for a
        lane that does not draw its pheromone)."""
        style, group = self.style, self.group
        segs, seg_cols = tour_segments(snap, style.short, style.long)
        group.set_segments(self.ants, segs, seg_cols, self.ants_z)
        group.set_segments(self.best, polyline_segments(snap.best_path), style.best,
                           self.best_z)
        if not style.pheromone:
            return float("nan"), float("nan")
        u = self.unit
        pts, values = pheromone_points(snap, portals)
        if len(values):
            vlo, vhi = float(values.min()), float(values.max())
            norm = (values - vlo) / (vhi - vlo) if vhi > vlo else np.full_like(values, 0.5)
        else:
            vlo = vhi = 0.0
            norm = values
        heat = colors.heat(norm)
        set_cloud(group["pheromone"], lift(pts, 1.2 * u), heat)
        bars = group["pheromone/bars"]
        bars.points = pheromone_bars(pts, norm, 1.2 * u, BAR_HEIGHT * 200.0 * u)
        bars.colors = np.repeat(heat[:, None, :], 2, axis=1)
        return vlo, vhi

    def walk(self, snap: Any, fraction: float) -> None:
        """Ants part-way along this iteration's tours (slow speeds): each ant has walked
        ``fraction`` of its own tour; the pheromone is not touched until they arrive."""
        style, u = self.style, self.unit
        segs, heads = walked_segments(np.asarray(snap.tours, dtype=np.float64), fraction)
        _, cols = tour_segments(snap, style.short, style.long)
        self.group.set_segments(self.ants, segs,
                                cols if len(cols) == len(segs) else style.short, self.ants_z)
        head_cols = np.broadcast_to(np.asarray(style.short, np.uint8), (len(heads), 3))
        set_cloud(self.group["ant_heads"], lift(heads, 1.0 * u), head_cols.copy())

    def stop_walk(self) -> None:
        """No ant heads (the ants have arrived)."""
        heads = self.group["ant_heads"]
        if len(heads.points):
            set_cloud(heads, np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8))

    def remove(self) -> None:
        """Remove the lane's nodes (the race is over)."""
        self.group.remove_all()
