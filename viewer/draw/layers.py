"""The drawing's layers and node names: a leaf (no numpy, no viser) every view and panel reads.

A layer is what one checkbox of the Scene tab shows or hides; a node belongs to at most one
layer. :class:`Visibility` is the one record of which layers are shown, shared by the
:class:`~viewer.draw.drawing.Drawing` and every view it owns, so a checkbox reaches every node
of its layer whichever view made it.
"""

from __future__ import annotations

ROOT = "/antlink"
"""Every node of a session's drawing is under this name (one ``remove_by_name`` clears it)."""

# Layer name -> label shown on its checkbox. Order is the order of the checkboxes.
LAYERS: dict[str, str] = {
    "obstacles": "obstacles",
    "links": "free link lines",
    "labels": "V labels",
    "graph": "midpoint graph",
    "cells": "convex cells",
    "visibility": "visibility graph / global optimum",
    "dijkstra": "Dijkstra (N/M, tree, initial path)",
    "ants": "ant tours",
    "pheromone": "pheromone",
    "best": "best path",
    "corridor": "corridor optimum (ghost, once revealed)",
    "corridors": "competing corridors (K > 1)",
}
HIDDEN_UNTIL_REVEALED = frozenset({"corridor", "visibility/path"})
"""Nodes that give the answer away: shown only after "Reveal optimum"."""
DEFAULT_HIDDEN = frozenset({"cells", "visibility", "graph"})
WALL_HEIGHT = 0.03
"""Obstacle height in field extents; labels float just above it so walls never hide them."""
BAR_HEIGHT = 0.12
"""Tallest pheromone bar, in field extents."""
MAX_AUTO_LABELS = 80
"""Scenes with more link lines start with their V labels hidden."""


def node_name(key: str) -> str:
    """The scene name of the node a view keeps under ``key`` (``"ants"`` -> ``/antlink/ants``)."""
    return f"{ROOT}/{key}"


class Visibility:
    """Which layers are shown (the checkboxes), whether the answer is revealed, and whether
    the user chose the labels layer themselves (then a new scene keeps their choice)."""

    def __init__(self) -> None:
        self.layers: dict[str, bool] = {k: k not in DEFAULT_HIDDEN for k in LAYERS}
        self.revealed = False
        self.labels_chosen = False

    def shown(self, layer: str, key: str) -> bool:
        """Whether node ``key`` of ``layer`` is to be seen now."""
        return self.layers[layer] and (self.revealed or key not in HIDDEN_UNTIL_REVEALED)
