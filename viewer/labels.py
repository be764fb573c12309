"""The V labels of the link-line midpoints, kept in step with the links only while shown.

Every label is a node of its own (viser has no batched labels), so moving them costs a
message each. An edit of forest renumbers most of its 464 links (they are sorted by length),
and moving their labels took ~30 ms of the edit's ~170, while the layer is hidden there by
default (more than ``MAX_AUTO_LABELS`` links). So the labels' nodes follow the midpoints
only while the layer is shown: a hidden layer just records where the labels belong
(``Drawing.label_target``), and showing it brings the nodes there first.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from viewer.drawing import ROOT
from viewer.primitives import lift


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
        key, pos = f"labels/V{k + 1}", tuple(lift(mids[k], z))
        if key in d.nodes:
            d.nodes[key].position = pos
        else:
            d.nodes[key] = d.api.add_label(f"{ROOT}/{key}", f"V{k + 1}", position=pos,
                                           anchor="bottom-center", font_screen_scale=0.75,
                                           visible=shown)
    k = len(mids) + 1
    while f"labels/V{k}" in d.nodes:
        d.nodes.pop(f"labels/V{k}").remove()
        k += 1
    keys = [f"labels/V{k + 1}" for k in range(len(mids))]
    d.layer_keys["labels"] = keys
    d.layers["labels"] = [d.nodes[k] for k in keys]
    d.label_points = mids
