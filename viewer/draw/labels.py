"""Labels: the V labels of the link-line midpoints and Dijkstra's distance labels, each
placed only when it can be seen.

Every label is a node of its own (viser has no batched labels), so moving them costs a
message each. An edit of forest renumbers most of its 464 links (they are sorted by length),
and moving their labels took ~30 ms of the edit's ~170, while the layer is hidden there by
default (more than ``MAX_AUTO_LABELS`` links). So the labels' nodes follow the midpoints
only while the layer is shown: a hidden layer just records where the labels belong
(``Drawing.label_target``), and showing it brings the nodes there first.

The same holds for the distance labels on the midpoint graph's nodes (scenes of at most
``MAX_AUTO_LABELS`` nodes): they show text only while Dijkstra is animated, so a new route
records their points and the labels move there when the animation first shows them (an edit
skips the animation: warehouse's 73 labels cost ~10 ms of every edit).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planner.freespace.graph import link_name
from viewer.draw.primitives import lift


def _name(key: str) -> str:
    """A node's scene name (``viewer.draw.drawing`` imports this module: ROOT is read late)."""
    from viewer.draw.drawing import ROOT

    return f"{ROOT}/{key}"


def set_label_target(d: Any, mids: np.ndarray) -> None:
    """The labels belong at ``mids`` (V1 at mids[0], ...): placed now if the layer is
    shown, else when it is (``sync_labels``)."""
    d.label_target = np.asarray(mids, dtype=np.float64).reshape(-1, 2)
    if d._shown("labels", "labels"):
        sync_labels(d)


def sync_labels(d: Any) -> None:
    """Make the label nodes those of ``d.label_target``: move only the labels whose point
    changed, add the missing ones, remove those beyond the last link."""
    mids = getattr(d, "label_target", None)
    if mids is None:
        return
    before = np.asarray(getattr(d, "label_points", np.zeros((0, 2))))
    if before.shape == mids.shape and (before == mids).all():
        return
    z = d.wall + 0.5 * d.unit
    same = np.zeros(len(mids), dtype=bool)
    n = min(len(before), len(mids))
    same[:n] = (before[:n] == mids[:n]).all(axis=1)
    shown = d._shown("labels", "labels")
    for k in np.flatnonzero(~same).tolist():
        key, pos = f"labels/{link_name(k)}", tuple(lift(mids[k], z))
        if key in d.nodes:
            d.nodes[key].position = pos
        else:
            d.nodes[key] = d.api.add_label(_name(key), link_name(k), position=pos,
                                           anchor="bottom-center", font_screen_scale=0.75,
                                           visible=shown)
    k = len(mids)
    while f"labels/{link_name(k)}" in d.nodes:
        d.nodes.pop(f"labels/{link_name(k)}").remove()
        k += 1
    keys = [f"labels/{link_name(k)}" for k in range(len(mids))]
    d.layer_keys["labels"] = keys
    d.layers["labels"] = [d.nodes[k] for k in keys]
    d.label_points = mids


def set_distance_labels(d: Any, pts: np.ndarray) -> None:
    """One label per graph node (small graphs only: hundreds of labels would bury a scene
    like forest), emptied and hidden; they are moved to ``pts`` when first shown."""
    from viewer.draw.drawing import MAX_AUTO_LABELS

    n = len(pts) if len(pts) <= MAX_AUTO_LABELS else 0
    # Labels already there are kept, not re-added (a label costs ~2 ms to create).
    for key in [k for k in d.nodes if k.startswith("dist/") and int(k[5:]) >= n]:
        d.nodes.pop(key).remove()
    keep = [k for k in d.layer_keys["dijkstra"] if not k.startswith("dist/")]
    d.layer_keys["dijkstra"] = keep
    d.layers["dijkstra"] = [d.nodes[k] for k in keep]
    d.dist_labels = []
    d.dist_points = np.asarray(pts[:n], dtype=np.float64)
    d.dist_placed = False
    for i in range(n):
        key = f"dist/{i}"
        h = d.nodes.get(key)
        if h is None:
            h = d.nodes[key] = d.api.add_label(_name(key), "", anchor="top-center",
                                               font_screen_scale=0.7, visible=False)
        elif h.text:
            h.text = ""
        if h.visible:
            h.visible = False
        d.layers["dijkstra"].append(h)
        d.layer_keys["dijkstra"].append(key)
        d.dist_labels.append(h)


def show_distances(d: Any, step: Any | None, finished: bool) -> None:
    """Tentative distances on the nodes: "∞" unreached, "✓ d" settled, "▶ d" current."""
    labels = getattr(d, "dist_labels", [])
    show = not finished and step is not None and d.visible["dijkstra"]
    if show and not d.dist_placed:
        z = d.wall + 0.5 * d.unit
        for h, p in zip(labels, d.dist_points):
            h.position = tuple(lift(p, z))
        d.dist_placed = True
    for i, h in enumerate(labels):
        if not show:
            if h.visible:
                h.visible = False
            continue
        dist = float(step.dist[i])
        mark = "▶ " if i == step.settled else ("✓ " if i in d._settled else "")
        text = f"{mark}{dist:.1f}" if math.isfinite(dist) else "∞"
        if h.text != text:
            h.text = text
        if not h.visible:
            h.visible = True
