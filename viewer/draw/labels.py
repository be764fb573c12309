"""Labels: the V labels of the link-line midpoints and Dijkstra's distance labels, each
placed only when it can be seen.

Every label is a node of its own (viser has no batched labels), so moving them costs a
message each. An edit of forest renumbers most of its 464 links (they are sorted by length),
and moving their labels took ~30 ms of the edit's ~170, while the layer is hidden there by
default (more than ``MAX_AUTO_LABELS`` links). So the labels' nodes follow the midpoints
only while the layer is shown: a hidden layer just records where the labels belong
(``Labels.target``), and showing it brings the nodes there first.

The same holds for the distance labels on the midpoint graph's nodes (scenes of at most
``MAX_AUTO_LABELS`` nodes): they show text only while Dijkstra is animated, so a new route
records their points and the labels move there when the animation first shows them (an edit
skips the animation: warehouse's 73 labels cost ~10 ms of every edit).
"""

from __future__ import annotations

import math
from collections.abc import Set
from typing import Any

import numpy as np

from planner.freespace.graph import link_name
from viewer.draw.layers import MAX_AUTO_LABELS, Visibility, node_name
from viewer.draw.nodes import NodeGroup
from viewer.draw.primitives import lift


class Labels:
    """The label nodes of one drawing: ``labels/V1 ..`` (layer "labels") and ``dist/0 ..``
    (layer "dijkstra"), made under ``/antlink`` of ``api`` when they are first shown."""

    def __init__(self, api: Any, visibility: Visibility) -> None:
        self.visibility = visibility
        self.group = NodeGroup(api, visibility)
        self.z = 0.0
        self.target: np.ndarray | None = None
        """Where the V labels belong (V1 at target[0], ...); None before a scene."""
        self.points = np.zeros((0, 2))
        """Where the V label nodes are."""
        self.dist_labels: list[Any] = []
        self.dist_points = np.zeros((0, 2))
        self.dist_placed = False

    def build(self, z: float) -> None:
        """A new scene (its nodes already removed with the whole tree): labels float at ``z``."""
        self.group.forget()
        self.z = z
        self.target = None
        self.points = np.zeros((0, 2))
        self.dist_labels = []
        self.dist_points = np.zeros((0, 2))
        self.dist_placed = False

    @property
    def shown(self) -> bool:
        """Whether the V labels layer is shown."""
        return self.visibility.shown("labels", "labels")

    def set_target(self, mids: np.ndarray) -> None:
        """The labels belong at ``mids`` (V1 at mids[0], ...): placed now if the layer is
        shown, else when it is (``sync``)."""
        self.target = np.asarray(mids, dtype=np.float64).reshape(-1, 2)
        if self.shown:
            self.sync()

    def sync(self) -> None:
        """Make the label nodes those of ``target``: move only the labels whose point
        changed, add the missing ones, remove those beyond the last link."""
        mids = self.target
        if mids is None:
            return
        before = self.points
        if before.shape == mids.shape and (before == mids).all():
            return
        group = self.group
        same = np.zeros(len(mids), dtype=bool)
        n = min(len(before), len(mids))
        same[:n] = (before[:n] == mids[:n]).all(axis=1)
        shown = self.shown
        for k in np.flatnonzero(~same).tolist():
            key, pos = f"labels/{link_name(k)}", tuple(lift(mids[k], self.z))
            if key in group:
                group[key].position = pos
            else:
                group.keep("labels", key, group.api.add_label(
                    node_name(key), link_name(k), position=pos, anchor="bottom-center",
                    font_screen_scale=0.75, visible=shown))
        k = len(mids)
        while f"labels/{link_name(k)}" in group:
            group.remove(f"labels/{link_name(k)}")
            k += 1
        self.points = mids

    def show_all(self, shown: bool) -> None:
        """Show or hide every V label node (the layer flipped with a scene's link count)."""
        for key in self.group.keys_in("labels"):
            self.group[key].visible = shown

    def set_graph_points(self, pts: np.ndarray) -> None:
        """One distance label per graph node (small graphs only: hundreds of labels would
        bury a scene like forest), emptied and hidden; they are moved to ``pts`` when first
        shown."""
        group = self.group
        n = len(pts) if len(pts) <= MAX_AUTO_LABELS else 0
        # Labels already there are kept, not re-added (a label costs ~2 ms to create).
        for key in [k for k in group if k.startswith("dist/") and int(k[5:]) >= n]:
            group.remove(key)
        self.dist_labels = []
        self.dist_points = np.asarray(pts[:n], dtype=np.float64)
        self.dist_placed = False
        for i in range(n):
            key = f"dist/{i}"
            label = group.handles.get(key)
            if label is None:
                label = group.api.add_label(node_name(key), "", anchor="top-center",
                                        font_screen_scale=0.7, visible=False)
            elif label.text:
                label.text = ""
            if label.visible:
                label.visible = False
            group.keep("dijkstra", key, label)
            self.dist_labels.append(label)

    def show_distances(self, step: Any | None, settled: Set[int], finished: bool) -> None:
        """Tentative distances on the nodes: "∞" unreached, "✓ d" settled, "▶ d" current."""
        show = not finished and step is not None and self.visibility.layers["dijkstra"]
        if show and not self.dist_placed:
            for label, p in zip(self.dist_labels, self.dist_points):
                label.position = tuple(lift(p, self.z))
            self.dist_placed = True
        for i, label in enumerate(self.dist_labels):
            if not show or step is None:
                if label.visible:
                    label.visible = False
                continue
            dist = float(step.dist[i])
            mark = "▶ " if i == step.settled else ("✓ " if i in settled else "")
            text = f"{mark}{dist:.1f}" if math.isfinite(dist) else "∞"
            if label.text != text:
                label.text = text
            if not label.visible:
                label.visible = True
